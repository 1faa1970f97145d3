//! `arm.gif`: the arm drawn moving, one frame per 1/25 s of animation, from a recorded
//! trajectory (the columns of `trajectory.csv`) and the arm's description (the resolved
//! scenario's true arm: URDF geometry, payload, end stops). Because only recorded columns go in,
//! [`animate_folder`] draws any finished run from its folder.
//!
//! What a frame shows, in the plane the arm turns in (seen along stage 1's motor axis: from
//! above for a horizontal arm, from the side, up being up, when gravity lies in that plane):
//! - each hub and link as its collision shapes (URDF `<collision>`, projected: the convex hull
//!   of the shape's outline), each link also as a segment from its joint to the next joint (or
//!   the tip), and a thin line where the link would be without deflection (α = 0): the lag
//!   between the two is the flexible joint's deflection;
//! - the deflections α_j drawn magnified by the factor printed on the frame (`α × 50`) when
//!   their peak is below 5° ([`magnification`]); the factor is 1 otherwise;
//! - the tip (a dot) and, for a run with a reference, the tip's reference position: the arm in
//!   grey with every link at its reference angle xd_j and no deflection;
//! - end stops (`[[plant.end_stops]]`, the posts) and the payload (`[plant.payload]`);
//! - the clock, and under the arm a strip of the tracking error e1_j = y_j − xd_j (degrees)
//!   growing as the run goes.
//!
//! Timing ([`frame_plan`]): at most 25 frames per second and 30 s of animation; a run longer
//! than 30 s plays faster, and the frame says by how much. Frames show the recorded sample
//! nearest their time, the last one the run's last sample.
//!
//! Frames are drawn with plotters' bitmap backend and encoded with the `gif` crate: one
//! palette for the whole animation (the drawing colours exactly, greys and a colour cube for
//! anti-aliased edges), and each frame after the first carries only the rectangle of pixels
//! that changed, the unchanged ones transparent. The file is written atomically.

use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};
use plotters::coord::Shift;
use plotters::prelude::*;

use super::plot::{register_font, COLORS, FONT};

mod draw;
mod encode;

use crate::error::{Error, Result};
use crate::model::{ArmDescription, Shape, ShapeDesc};
use crate::scenario::Scenario;
use draw::*;
use encode::*;

/// The animation's file name in a run folder.
pub const GIF_NAME: &str = "arm.gif";
/// Frames per second of animation (a GIF frame lasts a whole number of 1/100 s: 4).
pub const FPS: u32 = 25;
/// The longest animation, s: a longer run plays faster.
pub const MAX_SECONDS: f64 = 30.0;
/// Frame size, pixels.
pub const WIDTH: u32 = 560;
/// Frame height, pixels: the arm's panel above the error strip.
pub const HEIGHT: u32 = 440;
/// Height of the e1 strip at the bottom, pixels.
const STRIP_HEIGHT: u32 = 110;
/// Height of the text line at the top, pixels.
const HEADER: u32 = 26;
/// The deflection peak below which α is drawn magnified, rad (5°).
pub const MAGNIFY_BELOW: f64 = 5.0 * std::f64::consts::PI / 180.0;
/// The largest magnified peak deflection, rad (20°): the factor is the largest of 1, 2, 5,
/// 10, 20, 50, … that keeps k · max|α| at or below it.
pub const MAGNIFIED_PEAK: f64 = 20.0 * std::f64::consts::PI / 180.0;

const TIP_COLOR: RGBColor = RGBColor(213, 94, 0);
const LINK_COLOR: RGBColor = RGBColor(0, 114, 178);
const GHOST_COLOR: RGBColor = RGBColor(185, 185, 185);
const PAYLOAD_COLOR: RGBColor = RGBColor(230, 159, 0);
const STOP_COLOR: RGBColor = RGBColor(70, 70, 70);
const HUB_FILL: RGBColor = RGBColor(205, 212, 222);
const LINK_FILL: RGBColor = RGBColor(214, 232, 246);
const OUTLINE: RGBColor = RGBColor(95, 105, 120);
const STRIP_FRAME: RGBColor = RGBColor(150, 150, 150);
const STRIP_ZERO: RGBColor = RGBColor(210, 210, 210);
const TEXT_GREY: RGBColor = RGBColor(60, 60, 60);

/// Options of an animation.
#[derive(Clone, Debug, Default)]
pub struct AnimateOptions {
    /// The factor α is drawn magnified by; `None`: [`magnification`] of the run's peak.
    pub magnify: Option<f64>,
}

/// When the frames are: `times` (s, simulated), each shown for 1/[`FPS`] s; `speed` is the
/// simulated time per second of animation (1 = real time).
#[derive(Clone, Debug, PartialEq)]
pub struct FramePlan {
    pub times: Vec<f64>,
    pub speed: f64,
}

/// The frames of a run from `t0` to `t1` (s): n = min(⌈(t1 − t0) · FPS⌉ + 1, 30 s · FPS)
/// frames evenly spaced from t0 to t1 inclusive, so a run up to 30 s plays in real time
/// (slightly slower when its length is not a whole number of frames) and a longer one at
/// speed (t1 − t0) · FPS / (n − 1).
pub fn frame_plan(t0: f64, t1: f64) -> FramePlan {
    let span = (t1 - t0).max(0.0);
    let fps = f64::from(FPS);
    let max_frames = (MAX_SECONDS * fps).round() as usize;
    let n = (((span * fps) - 1e-9).ceil().max(0.0) as usize + 1).min(max_frames);
    if n < 2 {
        return FramePlan {
            times: vec![t1],
            speed: 1.0,
        };
    }
    let times = (0..n)
        .map(|k| {
            if k + 1 == n {
                t1
            } else {
                t0 + span * k as f64 / (n - 1) as f64
            }
        })
        .collect();
    FramePlan {
        times,
        speed: span * fps / (n - 1) as f64,
    }
}

/// The factor k the deflections are drawn magnified by, for a peak |α| of `peak` rad: 1 from
/// [`MAGNIFY_BELOW`] (5°) on; below it the largest of 1, 2, 5, 10, 20, 50, … with
/// k · peak ≤ [`MAGNIFIED_PEAK`] (20°).
pub fn magnification(peak: f64) -> f64 {
    if !(peak.is_finite() && peak > 0.0) || peak >= MAGNIFY_BELOW {
        return 1.0;
    }
    let mut k = 1.0;
    for decade in 0..12 {
        for m in [1.0, 2.0, 5.0] {
            let c = m * 10f64.powi(decade);
            if c * peak <= MAGNIFIED_PEAK {
                k = c;
            }
        }
    }
    k
}

/// The projection of the world onto a frame: screen axes `u` (right) and `v` (up), unit
/// vectors of the world spanning the arm's plane, and the pixels of a world point.
#[derive(Clone, Debug, PartialEq)]
pub struct View {
    pub u: Vector3<f64>,
    pub v: Vector3<f64>,
    /// Pixels per metre.
    pub scale: f64,
    /// The world point (projected: its u, v coordinates, m) at pixel `centre_px`.
    centre_m: (f64, f64),
    centre_px: (f64, f64),
}

impl View {
    /// The screen axes for `arm`: the plane normal to stage 1's motor axis a (world, at
    /// q = 0). With gravity g at more than ~6° from a (|ĝ × a| > 0.1), up is −g in the plane:
    /// v = unit(−ĝ projected), u = ±(v × a) with the sign making u's largest component positive
    /// (a vertical chain about y is seen with x right, z up). Otherwise the arm is seen from
    /// above (from the side −g points to; from +a without gravity): u = world x projected onto
    /// the plane (y when x is along a), v = n × u.
    fn axes(arm: &ArmDescription) -> (Vector3<f64>, Vector3<f64>) {
        let j = &arm.stages[0].motor_joint;
        let a = (j.origin_rot * j.axis).normalize();
        let g = arm.gravity;
        let up = if g.norm() > 0.0 {
            Some(-g.normalize())
        } else {
            None
        };
        let in_plane = |w: Vector3<f64>| w - a * a.dot(&w);
        if let Some(up) = up.filter(|up| in_plane(*up).norm() > 0.1) {
            let v = in_plane(up).normalize();
            let mut u = v.cross(&a);
            let big = u.iamax();
            if u[big] < 0.0 {
                u = -u;
            }
            (u, v)
        } else {
            let n = match up {
                Some(up) if up.dot(&a) < 0.0 => -a,
                _ => a,
            };
            let x = in_plane(Vector3::x());
            let u = if x.norm() > 0.1 {
                x.normalize()
            } else {
                in_plane(Vector3::y()).normalize()
            };
            (u, n.cross(&u))
        }
    }

    /// The pixel (x right, y down, from the frame's top left corner) of world point `p`, m.
    pub fn pixel(&self, p: &Vector3<f64>) -> (f64, f64) {
        let (x, y) = (p.dot(&self.u), p.dot(&self.v));
        (
            self.centre_px.0 + (x - self.centre_m.0) * self.scale,
            self.centre_px.1 - (y - self.centre_m.1) * self.scale,
        )
    }

    fn px(&self, p: &Vector3<f64>) -> (i32, i32) {
        let (x, y) = self.pixel(p);
        (x.round() as i32, y.round() as i32)
    }
}

/// A collision shape's outline in its body's frame: points whose projected convex hull is the
/// shape's silhouette, and spheres (centre, radius, m) whose projection is a disc.
#[derive(Clone, Debug, Default)]
struct Outline {
    points: Vec<Vector3<f64>>,
    spheres: Vec<(Vector3<f64>, f64)>,
}

impl Outline {
    /// The outline of `s` (URDF conventions: box centred, cylinder and capsule along z).
    fn of(s: &ShapeDesc) -> Outline {
        let place = |p: Vector3<f64>| s.xyz + s.rot * p;
        let ring = |r: f64, z: f64| {
            (0..16).map(move |i| {
                let a = i as f64 * std::f64::consts::TAU / 16.0;
                Vector3::new(r * a.cos(), r * a.sin(), z)
            })
        };
        let mut o = Outline::default();
        match &s.shape {
            Shape::Box { size } => {
                for i in 0..8 {
                    let sign = |b: usize| if i & b == 0 { -0.5 } else { 0.5 };
                    o.points.push(place(Vector3::new(
                        sign(1) * size.x,
                        sign(2) * size.y,
                        sign(4) * size.z,
                    )));
                }
            }
            Shape::Cylinder { radius, length } => {
                for z in [-0.5 * length, 0.5 * length] {
                    o.points.extend(ring(*radius, z).map(place));
                }
            }
            Shape::Capsule { radius, length } => {
                for z in [-0.5 * length, 0.5 * length] {
                    o.spheres.push((place(Vector3::new(0.0, 0.0, z)), *radius));
                }
            }
            Shape::Sphere { radius } => o.spheres.push((place(Vector3::zeros()), *radius)),
            Shape::Mesh { vertices, .. } => o.points.extend(vertices.iter().map(|v| place(*v))),
        }
        o
    }

    /// The silhouette under `pose` (body → world) in the screen plane of `view`, m: the convex
    /// hull of the projected points and of 16 points around each projected sphere.
    fn silhouette(
        &self,
        pose: &Isometry3<f64>,
        u: &Vector3<f64>,
        v: &Vector3<f64>,
    ) -> Vec<[f64; 2]> {
        let mut pts: Vec<[f64; 2]> = self
            .points
            .iter()
            .map(|p| {
                let w = pose * nalgebra::Point3::from(*p);
                [w.coords.dot(u), w.coords.dot(v)]
            })
            .collect();
        for (c, r) in &self.spheres {
            let w = (pose * nalgebra::Point3::from(*c)).coords;
            let (x, y) = (w.dot(u), w.dot(v));
            for i in 0..16 {
                let a = i as f64 * std::f64::consts::TAU / 16.0;
                pts.push([x + r * a.cos(), y + r * a.sin()]);
            }
        }
        convex_hull(pts)
    }
}

/// The convex hull of `pts`, counter-clockwise (Andrew's monotone chain).
fn convex_hull(mut pts: Vec<[f64; 2]>) -> Vec<[f64; 2]> {
    pts.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    pts.dedup();
    if pts.len() < 3 {
        return pts;
    }
    let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    let mut hull: Vec<[f64; 2]> = Vec::with_capacity(2 * pts.len());
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &[f64; 2]>> = if pass == 0 {
            Box::new(pts.iter())
        } else {
            Box::new(pts.iter().rev())
        };
        for &p in iter {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0
            {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    hull
}

/// The arm as drawn: its description and what the scenario adds around it.
#[derive(Clone, Debug)]
pub struct ArmScene {
    arm: ArmDescription,
    /// Per stage: the hub's and the link's outlines.
    outlines: Vec<(Vec<Outline>, Vec<Outline>)>,
    /// Per stage: the end of link j's segment in its frame (the next joint's origin, or the
    /// tip), m.
    link_ends: Vec<Vector3<f64>>,
    /// Per end stop: the stage it is fixed to the link before (0: the base) and its outline.
    stops: Vec<(usize, Outline)>,
    /// The payload: 0-based stage, centre in the link frame (m), radius (m).
    payload: Option<(usize, Vector3<f64>, f64)>,
    has_reference: bool,
    title: String,
}

impl ArmScene {
    /// The scene of `sc`: its true arm (payload merged, base tilted), its end stops and
    /// payload, and whether it has a reference.
    pub fn of(sc: &Scenario) -> ArmScene {
        let arm = sc.true_arm.clone();
        let n = arm.n_stages();
        let outlines = arm
            .stages
            .iter()
            .map(|s| {
                (
                    s.hub.collision.iter().map(Outline::of).collect(),
                    s.link.collision.iter().map(Outline::of).collect(),
                )
            })
            .collect();
        let link_ends = (0..n)
            .map(|j| {
                if j + 1 < n {
                    arm.stages[j + 1].motor_joint.origin_xyz
                } else {
                    tip_point(&arm)
                }
            })
            .collect();
        let stops = sc
            .physics
            .end_stops
            .iter()
            .map(|e| {
                let mut o = Outline::default();
                for i in 0..8 {
                    let sign = |b: usize| if i & b == 0 { -1.0 } else { 1.0 };
                    let corner =
                        Vector3::new(sign(1) * e.half.x, sign(2) * e.half.y, sign(4) * e.half.z);
                    o.points.push(e.centre + e.rot * corner);
                }
                (e.stage, o)
            })
            .collect();
        let payload = sc.spec.plant.payload.as_ref().and_then(|p| {
            let stage = p.stage.unwrap_or(n).checked_sub(1)?;
            let at =
                p.position_m
                    .map(Vector3::from)
                    .or(if stage + 1 == n { arm.tip } else { None })?;
            Some((stage, at, p.radius_m))
        });
        ArmScene {
            outlines,
            link_ends,
            stops,
            payload,
            has_reference: sc.has_reference,
            title: format!("{} ({})", sc.spec.name, sc.plant_name()),
            arm,
        }
    }

    /// The number of stages N.
    pub fn n_stages(&self) -> usize {
        self.arm.n_stages()
    }

    /// The world poses (body frame → world) of every hub and link for the joint angles
    /// `theta[j]`, `alpha[j]` (rad), with the flexible joints at `alpha_scale` · α_j: hub j =
    /// T(j−1) · J(motor joint j) · R(axis, θ_j), link j = hub j · J(flex joint j) · R(axis,
    /// alpha_scale · α_j), where J is the joint's origin (URDF `<origin>`) and T(−1) the base =
    /// world frame. Also link j's pose at α_j = 0 (where it would be without deflection).
    pub fn poses(&self, theta: &[f64], alpha: &[f64], alpha_scale: f64) -> Vec<StagePose> {
        let mut parent = Isometry3::identity();
        let joint = |j: &crate::model::JointDesc, q: f64| {
            Isometry3::from_parts(
                Translation3::from(j.origin_xyz),
                UnitQuaternion::from_rotation_matrix(&j.origin_rot)
                    * UnitQuaternion::from_axis_angle(&Unit::new_normalize(j.axis), q),
            )
        };
        self.arm
            .stages
            .iter()
            .enumerate()
            .map(|(j, s)| {
                let hub = parent * joint(&s.motor_joint, theta[j]);
                let link = hub * joint(&s.flex_joint, alpha_scale * alpha[j]);
                let rigid = hub * joint(&s.flex_joint, 0.0);
                parent = link;
                StagePose {
                    hub,
                    link,
                    undeflected: rigid,
                }
            })
            .collect()
    }

    /// The drawn tip point in the world, m, for the poses `p` ([`ArmScene::poses`]): the
    /// description's `<flexarm:tip>` in the last link, else the far end of the last link's
    /// collision geometry along the direction of its centre of mass.
    pub fn tip(&self, p: &[StagePose]) -> Vector3<f64> {
        (p[p.len() - 1].link * nalgebra::Point3::from(self.link_ends[p.len() - 1])).coords
    }
}

/// One stage's world poses ([`ArmScene::poses`]).
#[derive(Clone, Debug)]
pub struct StagePose {
    pub hub: Isometry3<f64>,
    pub link: Isometry3<f64>,
    /// The link's pose with its flexible joint at 0.
    pub undeflected: Isometry3<f64>,
}

/// The last link's tip point in its frame (see [`ArmScene::tip`]).
fn tip_point(arm: &ArmDescription) -> Vector3<f64> {
    if let Some(t) = arm.tip {
        return t;
    }
    let link = &arm.stages[arm.n_stages() - 1].link;
    let dir = if link.com.norm() > 1e-9 {
        link.com.normalize()
    } else {
        Vector3::x()
    };
    let pts: Vec<Vector3<f64>> = link
        .collision
        .iter()
        .map(Outline::of)
        .flat_map(|o| {
            let mut p = o.points;
            p.extend(o.spheres.iter().map(|(c, r)| c + dir * *r));
            p
        })
        .collect();
    match pts.iter().map(|p| p.dot(&dir)).reduce(f64::max) {
        Some(reach) if reach > 0.0 => dir * reach,
        _ => link.com,
    }
}

/// The recorded signals the animation reads, per stage (rad) and time (s).
struct Track {
    t: Vec<f64>,
    theta: Vec<Vec<f64>>,
    alpha: Vec<Vec<f64>>,
    xd: Vec<Vec<f64>>,
    y: Vec<Vec<f64>>,
}

impl Track {
    /// The columns `t`, and per stage `theta`, `alpha`, `xd`, `y` (`<name>_j` for N > 1).
    fn from_columns(cols: &[(String, Vec<f64>)], n: usize, source: &str) -> Result<Track> {
        let get = |name: String| -> Result<Vec<f64>> {
            let c = cols.iter().find(|(k, _)| *k == name).ok_or_else(|| {
                Error::Usage(format!(
                    "{source}: no column '{name}' (an arm of {n} stage(s) needs t and, per stage, xd, y, alpha, theta; docs/OUTPUTS.md)"
                ))
            })?;
            if let Some(i) = c.1.iter().position(|v| !v.is_finite()) {
                return Err(Error::Usage(format!(
                    "{source}: column '{name}', sample {}: not a finite number",
                    i + 1
                )));
            }
            Ok(c.1.clone())
        };
        let name = |s: &str, j: usize| {
            if n == 1 {
                s.to_string()
            } else {
                format!("{s}_{}", j + 1)
            }
        };
        let per = |s: &str| (0..n).map(|j| get(name(s, j))).collect::<Result<Vec<_>>>();
        let tr = Track {
            t: get("t".into())?,
            theta: per("theta")?,
            alpha: per("alpha")?,
            xd: per("xd")?,
            y: per("y")?,
        };
        let len = tr.t.len();
        if len == 0 {
            return Err(Error::Usage(format!("{source}: no samples to animate")));
        }
        if tr.t.windows(2).any(|w| w[1] < w[0]) {
            return Err(Error::Usage(format!(
                "{source}: column 't' decreases: not a recorded trajectory"
            )));
        }
        for c in [&tr.theta, &tr.alpha, &tr.xd, &tr.y] {
            if c.iter().any(|v| v.len() != len) {
                return Err(Error::Usage(format!(
                    "{source}: columns of different lengths"
                )));
            }
        }
        Ok(tr)
    }

    /// The index of the sample nearest time `t`.
    fn nearest(&self, t: f64) -> usize {
        let i = self.t.partition_point(|&s| s < t);
        if i == 0 {
            0
        } else if i == self.t.len() || t - self.t[i - 1] <= self.t[i] - t {
            i - 1
        } else {
            i
        }
    }
}

/// What [`write_gif`] drew: the file, the frames, the timing and the projection.
#[derive(Clone, Debug)]
pub struct Animation {
    pub path: PathBuf,
    pub plan: FramePlan,
    /// The factor the deflections were drawn magnified by.
    pub magnify: f64,
    pub view: View,
    /// The trajectory sample shown in each frame (0-based).
    pub samples: Vec<usize>,
}

type DrawResult = std::result::Result<(), Box<dyn std::error::Error>>;

/// Draws the run recorded in `columns` (the columns of `trajectory.csv`, SI units) of the arm
/// of `scenario` into the GIF `path` (atomically); returns what it drew.
pub fn write_gif(
    path: &Path,
    scenario: &Scenario,
    columns: &[(String, Vec<f64>)],
    opts: &AnimateOptions,
) -> Result<Animation> {
    let m = Movie::new(scenario, columns, opts, &path.display().to_string())?;
    let err = |e: &dyn std::fmt::Display| Error::io(path, format!("animation failed: {e}"));
    let (w, h) = (WIDTH as usize, HEIGHT as usize);
    let mut rgb = vec![0u8; 3 * w * h];
    let mut gif = GifWriter::new(w, h);
    crate::report::with_atomic(path, |tmp| {
        let file = std::fs::File::create(tmp).map_err(|e| Error::io(tmp, e))?;
        let mut enc = gif::Encoder::new(
            std::io::BufWriter::new(file),
            WIDTH as u16,
            HEIGHT as u16,
            &quantizer().palette,
        )
        .map_err(|e| err(&e))?;
        enc.set_repeat(gif::Repeat::Infinite).map_err(|e| err(&e))?;
        for k in 0..m.frames.len() {
            {
                let root =
                    BitMapBackend::with_buffer(&mut rgb, (WIDTH, HEIGHT)).into_drawing_area();
                m.draw(&root, k).map_err(|e| err(&e))?;
                root.present().map_err(|e| err(&e))?;
            }
            gif.push(&mut enc, &rgb).map_err(|e| err(&e))?;
        }
        let mut out = enc.into_inner().map_err(|e| err(&e))?;
        std::io::Write::flush(&mut out).map_err(|e| Error::io(tmp, e))
    })?;
    Ok(m.into_animation(path))
}

/// Draws the one frame of [`write_gif`]'s animation nearest simulated time `t` (s) into the
/// PNG `path` (atomically, full colour); returns the animation's description.
pub fn write_frame_png(
    path: &Path,
    scenario: &Scenario,
    columns: &[(String, Vec<f64>)],
    t: f64,
    opts: &AnimateOptions,
) -> Result<Animation> {
    let m = Movie::new(scenario, columns, opts, &path.display().to_string())?;
    let k = m
        .plan
        .times
        .partition_point(|&s| s < t)
        .min(m.frames.len() - 1);
    let k = if k > 0 && (t - m.plan.times[k - 1]) <= (m.plan.times[k] - t) {
        k - 1
    } else {
        k
    };
    let err = |e: &dyn std::fmt::Display| Error::io(path, format!("drawing failed: {e}"));
    crate::report::with_atomic(path, |tmp| {
        let root = BitMapBackend::new(tmp, (WIDTH, HEIGHT)).into_drawing_area();
        m.draw(&root, k).map_err(|e| err(&e))?;
        root.present().map_err(|e| err(&e))
    })?;
    Ok(m.into_animation(path))
}

/// Draws `<dir>/arm.gif` from a finished run's folder: its resolved `scenario.toml` (the arm:
/// URDF, payload, tilt, end stops) and its `trajectory.csv`.
pub fn animate_folder(dir: &Path, opts: &AnimateOptions) -> Result<Animation> {
    let (sc, cols) = read_folder(dir)?;
    write_gif(&dir.join(GIF_NAME), &sc, &cols, opts)
}

/// Draws the frame of `<dir>`'s animation nearest time `t` (s) into `<dir>/arm_<t>s.png`
/// ([`write_frame_png`]).
pub fn frame_of_folder(dir: &Path, t: f64, opts: &AnimateOptions) -> Result<Animation> {
    let (sc, cols) = read_folder(dir)?;
    write_frame_png(&dir.join(format!("arm_{t}s.png")), &sc, &cols, t, opts)
}

/// Trajectory columns: (name, samples), as [`super::trajectory_columns`] gives them.
type Columns = Vec<(String, Vec<f64>)>;

/// The resolved scenario and the trajectory columns of a run folder.
fn read_folder(dir: &Path) -> Result<(Scenario, Columns)> {
    let toml = dir.join("scenario.toml");
    let csv = dir.join("trajectory.csv");
    for f in [&toml, &csv] {
        if !f.is_file() {
            return Err(Error::Usage(format!(
                "{}: no such file; give a run's folder (it holds scenario.toml and trajectory.csv, as `flexarm run` writes them)",
                f.display()
            )));
        }
    }
    let sc = Scenario::from_file(&toml)?;
    let cols = read_trajectory_csv(&csv)?;
    Ok((sc, cols))
}

/// Reads a `trajectory.csv` ([`super::trajectory_csv`]) as (column name, values) in its
/// order; a column whose every cell is empty (the sliding variables of a law without them)
/// is left out.
pub fn read_trajectory_csv(path: &Path) -> Result<Vec<(String, Vec<f64>)>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let bad = |line: usize, msg: String| Error::Usage(format!("{}:{line}: {msg}", path.display()));
    let mut lines = text.lines();
    let header = lines
        .next()
        .ok_or_else(|| bad(1, "empty file: no header".into()))?;
    let names: Vec<&str> = header.split(',').collect();
    let mut cols: Vec<Vec<Option<f64>>> = vec![Vec::new(); names.len()];
    for (i, line) in lines.enumerate() {
        let cells: Vec<&str> = line.split(',').collect();
        if cells.len() != names.len() {
            return Err(bad(
                i + 2,
                format!("{} cells, the header has {}", cells.len(), names.len()),
            ));
        }
        for (k, c) in cells.iter().enumerate() {
            cols[k].push(if c.is_empty() {
                None
            } else {
                Some(c.parse::<f64>().map_err(|_| {
                    bad(
                        i + 2,
                        format!("column '{}': '{c}' is not a number", names[k]),
                    )
                })?)
            });
        }
    }
    let mut out = Vec::new();
    for (name, col) in names.iter().zip(cols) {
        if col.iter().all(Option::is_none) && !col.is_empty() {
            continue;
        }
        let values: Option<Vec<f64>> = col.into_iter().collect();
        let values = values.ok_or_else(|| {
            Error::Usage(format!(
                "{}: column '{name}' has empty cells among its numbers; give a trajectory.csv as flexarm writes it",
                path.display()
            ))
        })?;
        out.push((name.to_string(), values));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Frame counts from the rule n = min(⌈T · 25⌉ + 1, 750): a 20 s run is 501 frames at
    /// real time; 0.4 s is 11; 100 s is capped at 750 frames (30 s), playing at
    /// 100 · 25 / 749 ≈ 3.34× real time; frames start at t0 and end exactly at t1.
    #[test]
    fn frame_plan_caps_at_30_s() {
        let p = frame_plan(0.0, 20.0);
        assert_eq!(p.times.len(), 501);
        assert!((p.speed - 1.0).abs() < 1e-12);
        assert!((p.times[25] - 1.0).abs() < 1e-12);
        assert_eq!(p.times[500], 20.0);
        let p = frame_plan(0.0, 0.4);
        assert_eq!(p.times.len(), 11);
        let p = frame_plan(2.0, 102.0);
        assert_eq!(p.times.len(), 750);
        assert!((p.speed - 2500.0 / 749.0).abs() < 1e-12);
        assert_eq!(p.times[0], 2.0);
        assert_eq!(p.times[749], 102.0);
        assert_eq!(frame_plan(1.0, 1.0).times, vec![1.0]);
    }

    /// The factor for the SRV02's deflection: a 0.35° peak gives 50 (50 · 0.35° = 17.5° ≤ 20°,
    /// 100 · 0.35° = 35° > 20°); 3° gives 5; from 5° on, 1.
    #[test]
    fn magnification_keeps_the_peak_under_20_deg() {
        let d = |x: f64| x.to_radians();
        assert_eq!(magnification(d(0.35)), 50.0);
        assert_eq!(magnification(d(3.0)), 5.0);
        assert_eq!(magnification(d(5.0)), 1.0);
        assert_eq!(magnification(0.0), 1.0);
        assert_eq!(magnification(d(0.0009)), 20000.0);
    }

    /// Seen from above for the SRV02 (axis +z, gravity −z): x right, y up. A chain turning about
    /// +y under gravity −z is seen from the side: x right, z up (from −y). About +z with
    /// gravity +z (an arm mounted upside down) it is still seen from above, from −z: x right,
    /// y down.
    #[test]
    fn the_view_is_from_above_or_from_the_side() {
        let mut arm = ArmDescription::from_params(crate::model::ArmParams::paper());
        assert_eq!(View::axes(&arm), (Vector3::x(), Vector3::y()));
        arm.stages[0].motor_joint.axis = Vector3::y();
        assert_eq!(View::axes(&arm), (Vector3::x(), Vector3::z()));
        arm.stages[0].motor_joint.axis = Vector3::z();
        arm.gravity = -arm.gravity;
        assert_eq!(View::axes(&arm), (Vector3::x(), -Vector3::y()));
    }

    /// A trajectory.csv reads back as written; an all-empty column (a law without sliding
    /// variables) is left out, a partly empty one and a non-number are refused naming the
    /// column.
    #[test]
    fn trajectory_csv_reads_back() {
        let dir = std::env::temp_dir().join(format!("flexarm-csv-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("trajectory.csv");
        std::fs::write(&p, "t,y,s1\n0,4.8e-17,\n0.001,-0.25,\n").unwrap();
        let c = read_trajectory_csv(&p).unwrap();
        assert_eq!(c.len(), 2);
        assert_eq!(c[1], ("y".to_string(), vec![4.8e-17, -0.25]));
        std::fs::write(&p, "t,y,s1\n0,1,\n0.001,2,3\n").unwrap();
        assert!(read_trajectory_csv(&p)
            .unwrap_err()
            .to_string()
            .contains("'s1'"));
        std::fs::write(&p, "t,y\n0,x\n").unwrap();
        let e = read_trajectory_csv(&p).unwrap_err().to_string();
        assert!(e.contains(":2:") && e.contains("'y'"), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// The hull of a square's corners plus its centre is the four corners.
    #[test]
    fn hull_drops_interior_points() {
        let h = convex_hull(vec![
            [0.0, 0.0],
            [1.0, 0.0],
            [1.0, 1.0],
            [0.0, 1.0],
            [0.5, 0.5],
        ]);
        assert_eq!(h.len(), 4);
        assert!(!h.contains(&[0.5, 0.5]));
    }
}
