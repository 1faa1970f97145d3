//! What only the physics engine shows, checked against physics with a known answer: a tip
//! payload's pluck period, a tilted base's static deflection, an end stop's stop angle and
//! restitution, the flexible joint's mechanical range, and the geometry/inertial check.

use std::f64::consts::PI;
use std::path::Path;

use flexarm::model::ArmDescription;
use flexarm::scenario::Scenario;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// A scenario from TOML text (the SRV02, open loop at `volts`), resolved against the repo root.
fn open_loop(name: &str, plant: &str, extra: &str, x0: [f64; 4], volts: f64, t: f64) -> Scenario {
    let text = format!(
        "name = \"{name}\"\n[plant]\nkind = \"{plant}\"\ninitial_state_deg = {x0:?}\n{extra}\n\
         [controller]\nkind = \"open_loop\"\n[controller.profile]\nkind = \"constant\"\nvalue = {volts}\n\
         [timing]\ncoupling = \"sampled\"\nperiod_s = 1e-4\nduration_s = {t}\n\
         [output]\nrecord_every_s = 1e-4\n"
    );
    Scenario::from_str(&text, name, root(), name).unwrap()
}

/// Zero crossings (linear interpolation) of `x(t)` from − to +.
fn upward_crossings(t: &[f64], x: &[f64]) -> Vec<f64> {
    (1..x.len())
        .filter(|&i| x[i - 1] < 0.0 && x[i] >= 0.0)
        .map(|i| t[i - 1] + (t[i] - t[i - 1]) * (-x[i - 1]) / (x[i] - x[i - 1]))
        .collect()
}

/// A tip payload m at radius r on a link plucked against a held hub vibrates with the period
/// T = 2π √((Jarm + m r² + 2/5 m ρ²)/Ks) (ρ: the payload sphere's radius). The hub is held by
/// making its inertia 1e6 times larger (its motion then changes T by ~Jarm/Jeq = 1e-6). Both
/// plants, 0.5 % (the stated acceptance tolerance of docs/PHYSICS.md; symplectic Euler at 1e-4 s is off by ~(ωh)²/24 ≈
/// 1e-7, the period estimate from 8 crossings on a 1e-4 s grid by < 1e-4 relative).
#[test]
fn tip_payload_sets_the_plucked_period() {
    let (m, r, rho) = (0.05, 0.3, 0.01);
    let payload =
        format!("[plant.payload]\nmass_kg = {m}\nposition_m = [{r}, 0, 0]\nradius_m = {rho}\n");
    let nominal = ArmDescription::srv02().lumped().unwrap();
    let want = 2.0 * PI * ((nominal.jarm + m * r * r + 0.4 * m * rho * rho) / nominal.ks).sqrt();
    for plant in ["analytic", "rapier"] {
        let mut sc = open_loop(
            "pluck_payload",
            plant,
            &payload,
            [2.0, 0.0, 0.0, 0.0],
            0.0,
            5.0,
        );
        sc.true_arm.stages[0].hub.inertia *= 1e6;
        let out = sc.run(&mut |_| {}).unwrap();
        let st = &out.trajectory.stages[0];
        let c = upward_crossings(&out.trajectory.t, &st.alpha);
        assert!(c.len() >= 9, "{plant}: {} crossings", c.len());
        let period = (c[8] - c[0]) / 8.0;
        assert!(
            (period / want - 1.0).abs() < 5e-3,
            "{plant}: period {period} s, want {want} s"
        );
        // Without the payload the period is the bare link's: the payload really is there.
        let bare = 2.0 * PI * (nominal.jarm / nominal.ks).sqrt();
        assert!((period / bare - 1.0).abs() > 0.2);
    }
}

/// On a base tilted by φ about x the link (COM r_c along x at rest) feels the gravity torque
/// −m g r_c sin φ cos y about the motor axis, so at rest Ks α = −m g r_c sin φ cos y (statics
/// of the link alone: exact whatever the hub does). With a payload m_p at r_p the moment
/// m r_c becomes m r_c + m_p r_p. The hub is held (inertia ×1e6) and the flex joint damped
/// (Bf = 0.01 N m s/rad, which does not enter the statics) so the vibration dies out in the
/// 12 s run (decay rate Bf/2J ≈ 1 s⁻¹). Both plants, 1 % (the acceptance tolerance of docs/PHYSICS.md; what is left of
/// the vibration after 12 s is e^-12 of 3°).
#[test]
fn tilted_base_deflection_balances_gravity_against_the_spring() {
    let phi: f64 = 20.0;
    let (mp, rp) = (0.02, 0.25);
    let extra = format!(
        "[plant.tilt]\nangle_deg = {phi}\naxis = [1, 0, 0]\n[plant.payload]\nmass_kg = {mp}\nposition_m = [{rp}, 0, 0]\n"
    );
    let arm = ArmDescription::srv02();
    let link = &arm.stages[0].link;
    let moment = link.mass * link.com.x + mp * rp;
    let ks = arm.stages[0].stiffness;
    for plant in ["analytic", "rapier"] {
        let mut sc = open_loop("tilt", plant, &extra, [0.0; 4], 0.0, 12.0);
        sc.true_arm.stages[0].hub.inertia *= 1e6;
        sc.true_arm.stages[0].flex_damping = 0.01;
        if plant == "analytic" {
            // The tilted arm is not the 4-state model's: the analytic plant is the
            // articulated-body chain, which the scenario built from the unmodified arm.
            assert!(sc.chain.is_some());
            sc.chain = Some(std::sync::Arc::new(
                flexarm::dynamics::ChainModel::new(&sc.true_arm).unwrap(),
            ));
        }
        let out = sc.run(&mut |_| {}).unwrap();
        let st = &out.trajectory.stages[0];
        let (a, y) = (*st.alpha.last().unwrap(), *st.y.last().unwrap());
        let want = -moment * 9.81 * phi.to_radians().sin() * y.cos() / ks;
        assert!(
            (a / want - 1.0).abs() < 0.01,
            "{plant}: α = {} deg, statics want {} deg",
            a.to_degrees(),
            want.to_degrees()
        );
    }
}

/// A link driven into an end stop at ψ = 20° (4 V, starting at 60 deg/s):
/// - every impact rebounds at e times its approach rate (5 %);
/// - the link comes to rest against the stop, past ψ by a penetration below 0.5 mm at the
///   contact radius (rapier's contact is a soft constraint: it corrects penetration
///   gradually, so under the motor's push some remains; measured 0.12 mm);
/// - no energy is gained by a bounce: the mechanical energy just after an impact is at most
///   the energy just before (the motor is unpowered for this part: 0 V, so only the contact,
///   the damping and the spring act).
#[test]
fn end_stop_stops_the_link_and_rebounds_at_e() {
    for e in [0.0, 0.5, 0.8] {
        let stop = format!("[[plant.end_stops]]\nangle_deg = 20.0\nrestitution = {e}\n");
        let sc = open_loop("stop", "rapier", &stop, [0.0, 60.0, 0.0, 60.0], 4.0, 1.0);
        let out = sc.run(&mut |_| {}).unwrap();
        assert!(out.stopped.is_none());
        let (log, dropped) = out.contacts.as_ref().unwrap();
        assert_eq!(*dropped, 0);
        assert!(!log.is_empty(), "e = {e}: no contact");
        // Impacts: approach above 0.1 rad/s (slower episodes are the link settling against
        // the post), ended, except at e = 0, where the one impact never ends (a dead stop; its
        // rate_out is ẏ1 at the run's end). For e = 0 "5 % of e" would be no tolerance at all:
        // the rebound must then stay below 5e-4 of the impact rate (rapier gives exactly 0).
        let impacts: Vec<_> = log
            .iter()
            .filter(|c| c.rate_in > 0.1 && (!c.ongoing || e == 0.0))
            .collect();
        assert!(!impacts.is_empty(), "e = {e}: no impact in {log:?}");
        for c in impacts {
            let ratio = -c.rate_out / c.rate_in;
            assert!(
                (ratio - e).abs() <= 0.05 * e.max(0.01),
                "e = {e}: rebound ratio {ratio} at t = {}",
                c.t_start
            );
        }
        let y = &out.trajectory.stages[0].y;
        let reach = sc.physics.end_stops[0].contact_radius;
        let over = (y.iter().fold(f64::MIN, |a, &b| a.max(b)) - 20f64.to_radians()) * reach;
        assert!(over < 5e-4, "e = {e}: {over} m past the stop");
        assert!(
            (y.last().unwrap().to_degrees() - 20.0).abs() < 0.1,
            "e = {e}: rests at {} deg",
            y.last().unwrap().to_degrees()
        );
    }
    // Energy through one bounce, unpowered: E just after ≤ E just before.
    let stop = "[[plant.end_stops]]\nangle_deg = 10.0\nrestitution = 0.9\n";
    let sc = open_loop("bounce", "rapier", stop, [0.0, 200.0, 0.0, 200.0], 0.0, 0.3);
    let mut p = sc.rapier_plant().unwrap();
    p.reset(&sc.sim.x0).unwrap();
    let mut bounced = false;
    for k in 0..3000 {
        let before = p.energy();
        p.advance(k as f64 * 1e-4, 1e-4, &[0.0]).unwrap();
        let (log, _) = p.contact_log();
        if !bounced && !log.is_empty() {
            bounced = true;
            assert!(
                p.energy() <= before * (1.0 + 1e-12),
                "{} > {before}",
                p.energy()
            );
        }
    }
    assert!(bounced, "the unpowered link reached the stop");
}

/// The flexible joint's mechanical range holds the deflection: driven at 4 V against the
/// spring (the free arm deflects 9° under that push), a 5° range keeps |α| ≤ 5° + the joint
/// limit's softness (rapier corrects a limit violation like a contact: measured < 0.1°).
#[test]
fn flex_range_limits_the_deflection() {
    let free = open_loop("free", "rapier", "", [0.0; 4], 4.0, 0.5);
    let out = free.run(&mut |_| {}).unwrap();
    let max_free = out.trajectory.stages[0]
        .alpha
        .iter()
        .fold(0.0f64, |a, b| a.max(b.abs()));
    assert!(max_free.to_degrees() > 6.0, "{}", max_free.to_degrees());
    let sc = open_loop(
        "range",
        "rapier",
        "flex_range_deg = 5.0",
        [0.0; 4],
        4.0,
        0.5,
    );
    let out = sc.run(&mut |_| {}).unwrap();
    let max = out.trajectory.stages[0]
        .alpha
        .iter()
        .fold(0.0f64, |a, b| a.max(b.abs()));
    assert!(max.to_degrees() < 5.1, "{}", max.to_degrees());
    assert!(
        max.to_degrees() > 4.9,
        "the stop was reached: {}",
        max.to_degrees()
    );
}

/// Contact scenarios and the flex range exist only on rapier: the analytic plant refuses them
/// with the field and the fix.
#[test]
fn analytic_plant_refuses_contacts_with_the_field() {
    for (extra, field) in [
        ("[[plant.end_stops]]\nangle_deg = 20.0\n", "plant.end_stops"),
        ("flex_range_deg = 5.0\n", "plant.flex_range_deg"),
    ] {
        let text = format!(
            "name = \"x\"\n[plant]\nkind = \"analytic\"\n{extra}\n[controller]\nkind = \"open_loop\"\n[controller.profile]\nkind = \"constant\"\nvalue = 0.0\n[timing]\ncoupling = \"sampled\"\nperiod_s = 1e-4\nduration_s = 0.1\n"
        );
        let err = Scenario::from_str(&text, "x.toml", root(), "x")
            .err()
            .expect("refused")
            .to_string();
        assert!(err.contains(field) && err.contains("rapier"), "{err}");
    }
}

/// A URDF whose link inertial is twice what its box geometry gives gets a warning naming the
/// link and both values; the same file with the box's own inertia gets none. The box: 0.3 ×
/// 0.02 × 0.01 m of 60 g, Izz = m(a² + b²)/12.
#[test]
fn geometry_inertial_mismatch_is_a_warning_naming_the_link() {
    let (m, a, b, c) = (0.06f64, 0.3f64, 0.02f64, 0.01f64);
    let i = [b * b + c * c, a * a + c * c, a * a + b * b].map(|v| m * v / 12.0);
    let urdf = |scale: f64| {
        let text = std::fs::read_to_string(root().join("urdf/srv02_rotflex.urdf")).unwrap();
        let start = text.find("<link name=\"arm\">").unwrap();
        let end = start + text[start..].find("</link>").unwrap() + "</link>".len();
        let link = format!(
            "<link name=\"arm\"><inertial><origin xyz=\"0.15 0 0\" rpy=\"0 0 0\"/><mass value=\"{m}\"/>\
             <inertia ixx=\"{}\" ixy=\"0\" ixz=\"0\" iyy=\"{}\" iyz=\"0\" izz=\"{}\"/></inertial>\
             <collision><origin xyz=\"0.15 0 0\" rpy=\"0 0 0\"/><geometry><box size=\"{a} {b} {c}\"/></geometry></collision></link>",
            i[0] * scale, i[1] * scale, i[2] * scale
        );
        format!("{}{link}{}", &text[..start], &text[end..])
    };
    let good = ArmDescription::from_urdf_str(&urdf(1.0), "good.urdf").unwrap();
    assert!(good.warnings.is_empty(), "{:?}", good.warnings);
    let bad = ArmDescription::from_urdf_str(&urdf(2.0), "bad.urdf").unwrap();
    assert_eq!(bad.warnings.len(), 1, "{:?}", bad.warnings);
    let w = &bad.warnings[0];
    assert!(w.contains("link 'arm'") && w.contains("inertia"), "{w}");
    // Both values: the geometry's izz and the inertial's (twice it).
    let f = |v: f64| format!("{v:.6e}");
    assert!(w.contains(&f(i[2])) && w.contains(&f(2.0 * i[2])), "{w}");
}

/// A stop between two links of a chain: on the 2-stage 2DSFL, a post fixed to link 1 at
/// y2 = 15° (link 2's angle relative to link 1), link 2 driven into it (0.3 A on motor 2,
/// starting at 60 deg/s relative) while link 1 turns (from 90 deg/s, motor 1 unpowered). The
/// restitution acts on the relative normal velocity at the contact point, which is ẏ2 times
/// the radius (the post turns with link 1), so every impact rebounds at e times its relative
/// approach rate (5 %, as for the base's stop; measured 0.5004 and 0.5005); link 2 ends at
/// rest against it within 0.5 mm of penetration (measured 7e-6 m), while link 1, which
/// carries the post, has turned by more than 5°, so the stop is not a fixed one.
#[test]
fn end_stop_between_chain_links_stops_link_2_relative_to_link_1() {
    let e = 0.5;
    let text = format!(
        "name = \"chain_stop\"\n[plant]\nkind = \"rapier\"\nurdf = \"urdf/quanser_2dsfl.urdf\"\n\
         initial_state_deg = [0, 90, 0, 90, 0, 60, 0, 60]\n\
         [[plant.end_stops]]\nangle_deg = 15.0\nrestitution = {e}\nstage = 2\n\
         [controller]\nkind = \"open_loop\"\n\
         [[controller.profile]]\nkind = \"constant\"\nvalue = 0.0\n\
         [[controller.profile]]\nkind = \"constant\"\nvalue = 0.3\n\
         [timing]\ncoupling = \"sampled\"\nperiod_s = 1e-4\nduration_s = 1.5\n\
         [output]\nrecord_every_s = 1e-4\n"
    );
    let sc = Scenario::from_str(&text, "chain_stop", root(), "chain_stop").unwrap();
    let out = sc.run(&mut |_| {}).unwrap();
    assert!(out.stopped.is_none());
    let (log, dropped) = out.contacts.as_ref().unwrap();
    assert_eq!(*dropped, 0);
    let impacts: Vec<_> = log
        .iter()
        .filter(|c| c.rate_in > 0.1 && !c.ongoing)
        .collect();
    assert!(!impacts.is_empty(), "no impact in {log:?}");
    for c in &impacts {
        let ratio = -c.rate_out / c.rate_in;
        assert!(
            (ratio - e).abs() <= 0.05 * e,
            "rebound ratio {ratio} at t = {} ({c:?})",
            c.t_start
        );
    }
    let (y1, y2) = (&out.trajectory.stages[0].y, &out.trajectory.stages[1].y);
    let reach = sc.physics.end_stops[0].contact_radius;
    let over = (y2.iter().fold(f64::MIN, |a, &b| a.max(b)) - 15f64.to_radians()) * reach;
    assert!(over < 5e-4, "{over} m past the stop");
    let rest = y2.last().unwrap().to_degrees();
    assert!((rest - 15.0).abs() < 0.1, "link 2 rests at {rest} deg");
    // At rest against the post: its relative rate is what the soft contact leaves (< 1 deg/s).
    let rate = out.trajectory.stages[1].y_dot.last().unwrap().to_degrees();
    assert!(rate.abs() < 1.0, "link 2 still moves at {rate} deg/s");
    let y1_end = y1.last().unwrap().to_degrees();
    assert!(y1_end.abs() > 5.0, "link 1 did not turn: {y1_end} deg");
}
