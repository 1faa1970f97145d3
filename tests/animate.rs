//! `arm.gif` end to end: the frame count and timing of a short run, the file read back by the
//! `gif` crate's decoder, and the tip drawn in the last frame where the recorded trajectory
//! puts it.

use std::path::{Path, PathBuf};
use std::process::Command;

use flexarm::report::animate::{self, AnimateOptions, Animation, HEIGHT, WIDTH};
use flexarm::scenario::Scenario;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("flexarm-anim-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// A decoded GIF: its size, each frame's delay (1/100 s) and the picture after the last frame
/// (RGBA), frames composed as a viewer does (each frame's rectangle over the previous picture,
/// its transparent pixels letting it show through).
struct Decoded {
    size: (usize, usize),
    delays: Vec<u16>,
    last: Vec<u8>,
}

fn decode(path: &Path) -> Decoded {
    let mut opts = gif::DecodeOptions::new();
    opts.set_color_output(gif::ColorOutput::RGBA);
    let mut dec = opts
        .read_info(std::fs::File::open(path).unwrap())
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let (w, h) = (dec.width() as usize, dec.height() as usize);
    let mut canvas = vec![0u8; 4 * w * h];
    let mut delays = Vec::new();
    while let Some(f) = dec.read_next_frame().unwrap() {
        delays.push(f.delay);
        let (l, t, fw) = (f.left as usize, f.top as usize, f.width as usize);
        for (k, px) in f.buffer.chunks_exact(4).enumerate() {
            if px[3] == 0 {
                continue;
            }
            let (x, y) = (l + k % fw, t + k / fw);
            canvas[4 * (y * w + x)..4 * (y * w + x) + 4].copy_from_slice(px);
        }
    }
    Decoded {
        size: (w, h),
        delays,
        last: canvas,
    }
}

/// The centroid (pixels) of the arm panel's pixels of exactly the tip marker's colour
/// (213, 94, 0): the palette holds it exactly, and nothing else in the panel has it.
fn tip_pixel(d: &Decoded) -> (f64, f64) {
    let (w, _) = d.size;
    let (mut sx, mut sy, mut n) = (0.0, 0.0, 0.0);
    for (k, px) in d.last.chunks_exact(4).enumerate() {
        let (x, y) = (k % w, k / w);
        if y < 320 && px[..3] == [213, 94, 0] {
            sx += x as f64;
            sy += y as f64;
            n += 1.0;
        }
    }
    assert!(n >= 20.0, "the tip marker (a 5 px disc) has {n} pixels");
    (sx / n, sy / n)
}

fn last(cols: &[(String, Vec<f64>)], name: &str) -> f64 {
    let c = cols.iter().find(|(k, _)| k == name).unwrap();
    *c.1.last().unwrap()
}

type Columns = Vec<(String, Vec<f64>)>;

/// The paper's sine (the first embedded scenario), `duration` seconds long.
fn paper_sine(duration: f64) -> Scenario {
    Scenario::embedded()
        .remove(0)
        .modified(|s| s.timing.duration_s = duration)
        .unwrap()
}

/// Runs `sc`, draws its animation into `<dir>/arm.gif` and decodes it; also returns the
/// trajectory's columns.
fn run_and_animate(
    sc: &Scenario,
    dir: &Path,
    opts: &AnimateOptions,
) -> (Animation, Decoded, Columns) {
    let out = sc.run(&mut |_| {}).unwrap();
    let cols = flexarm::report::trajectory_columns(&out.trajectory, out.bands.is_some());
    let path = dir.join("arm.gif");
    let a = animate::write_gif(&path, sc, &cols, opts).unwrap();
    let d = decode(&path);
    (a, d, cols)
}

/// A 0.4 s run of the paper's sine: ⌈0.4 s · 25/s⌉ + 1 = 11 frames of 4/100 s each (0.44 s
/// in all, 25 frames per second), 560 × 440 pixels, the last frame at the last sample; the
/// file decodes.
#[test]
fn a_short_run_has_its_frames_at_25_per_second() {
    let dir = tmp("short");
    let (a, d, _) = run_and_animate(&paper_sine(0.4), &dir, &AnimateOptions::default());
    assert_eq!(d.size, (WIDTH as usize, HEIGHT as usize));
    assert_eq!(d.delays.len(), 11);
    assert!(d.delays.iter().all(|&x| x == 4), "{:?}", d.delays);
    assert_eq!(a.plan.times.len(), 11);
    assert_eq!(a.plan.times[10], 0.4);
    assert_eq!(
        a.samples[10], 400,
        "the last sample (1 ms recording, t = 0)"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The SRV02 seen from above: the tip drawn in the last frame is the far end of the link's
/// URDF box (0.149 + 0.5935/2 m from the axis, `urdf/srv02_rotflex.urdf`) at the angle
/// θ + k α of the last recorded sample (k: the magnification the animation reports),
/// projected by the animation's view. Tolerance 1 px per axis: the marker's centre is
/// rounded to the pixel grid (≤ 0.5 px) and a rasterised disc's centroid is within 0.5 px
/// of its centre. A wrong sign, a missing α or a mirrored view moves it by tens of pixels.
#[test]
fn the_srv02_tip_is_where_the_angles_put_it() {
    let dir = tmp("srv02-tip");
    let (a, d, cols) = run_and_animate(&paper_sine(1.0), &dir, &AnimateOptions::default());
    let (theta, alpha) = (last(&cols, "theta"), last(&cols, "alpha"));
    assert!(a.magnify > 1.0, "the SRV02's deflection is drawn magnified");
    let q = theta + a.magnify * alpha;
    let reach = 0.149 + 0.5935016849175746 / 2.0;
    let want = a.view.pixel(&nalgebra::Vector3::new(
        reach * q.cos(),
        reach * q.sin(),
        0.12,
    ));
    let got = tip_pixel(&d);
    assert!(
        (got.0 - want.0).abs() <= 1.0 && (got.1 - want.1).abs() <= 1.0,
        "tip drawn at {got:?}, expected {want:?}"
    );
    // Seen from above: world x to the right, y up.
    assert_eq!(a.view.u, nalgebra::Vector3::x());
    assert_eq!(a.view.v, nalgebra::Vector3::y());
    let _ = std::fs::remove_dir_all(&dir);
}

/// A chain: Quanser's 2DSFL (N = 2) in open loop, drawn without magnification, puts its tip
/// in the last frame at the recorded tip position (`tip_x`, `tip_y`, `tip_z`, which the
/// simulation computes with the articulated-body model's kinematics, independent of the
/// animation's), within 1 px per axis (as above).
#[test]
fn a_chain_tip_is_at_the_recorded_tip() {
    let sc = Scenario::from_file(&root().join("scenarios/nlink/openloop_2dsfl.toml"))
        .unwrap()
        .modified(|s| s.timing.duration_s = 1.0)
        .unwrap();
    let dir = tmp("chain-tip");
    let (a, d, out_cols) = run_and_animate(&sc, &dir, &AnimateOptions { magnify: Some(1.0) });
    let tip = nalgebra::Vector3::new(
        last(&out_cols, "tip_x"),
        last(&out_cols, "tip_y"),
        last(&out_cols, "tip_z"),
    );
    let want = a.view.pixel(&tip);
    let got = tip_pixel(&d);
    assert!(
        (got.0 - want.0).abs() <= 1.0 && (got.1 - want.1).abs() <= 1.0,
        "tip drawn at {got:?}, expected {want:?} (tip {tip:?})"
    );
    assert_eq!(d.delays.len(), 26);
    let _ = std::fs::remove_dir_all(&dir);
}

/// `flexarm run --animate` writes arm.gif in the run folder, and `flexarm animate` of that
/// folder (reading scenario.toml and trajectory.csv back) writes the same bytes; a folder
/// that is not a run's is refused with exit code 2 and a message naming the missing file.
#[test]
fn animate_redraws_a_finished_run_identically() {
    let out = tmp("cli");
    let scen = out.join("short.toml");
    std::fs::create_dir_all(&out).unwrap();
    let text = std::fs::read_to_string(root().join("scenarios/paper_sine.toml"))
        .unwrap()
        .replace("duration_s = 20.0", "duration_s = 0.3");
    assert!(text.contains("duration_s = 0.3"));
    std::fs::write(&scen, text).unwrap();
    let flexarm = |args: &[&std::ffi::OsStr]| {
        let st = Command::new(env!("CARGO_BIN_EXE_flexarm"))
            .args(args)
            .output()
            .unwrap();
        assert!(
            st.status.success(),
            "{}",
            String::from_utf8_lossy(&st.stderr)
        );
    };
    let os = |s: &'static str| std::ffi::OsStr::new(s);
    flexarm(&[
        os("run"),
        os("--animate"),
        os("--no-plots"),
        os("-q"),
        os("-o"),
        out.as_os_str(),
        scen.as_os_str(),
    ]);
    let gif = out.join("paper_sine").join("arm.gif");
    let first = std::fs::read(&gif).unwrap();
    std::fs::remove_file(&gif).unwrap();
    flexarm(&[os("animate"), out.join("paper_sine").as_os_str()]);
    assert!(
        first == std::fs::read(&gif).unwrap(),
        "the redrawn GIF differs"
    );
    let st = Command::new(env!("CARGO_BIN_EXE_flexarm"))
        .arg("animate")
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(st.status.code(), Some(2));
    let err = String::from_utf8_lossy(&st.stderr);
    assert!(
        err.contains("scenario.toml") && err.contains("run's folder"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&out);
}
