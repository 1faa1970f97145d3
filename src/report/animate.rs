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
use crate::error::{Error, Result};
use crate::model::{ArmDescription, Shape, ShapeDesc};
use crate::scenario::Scenario;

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

/// The palette index no colour uses: a frame's pixels unchanged since the previous frame.
const TRANSPARENT: u8 = 255;

/// The animation's one palette and the map from any RGB colour to its entry.
struct Quantizer {
    /// 256 RGB triplets; entry [`TRANSPARENT`] is never drawn.
    palette: Vec<u8>,
    /// Per 5-bit-per-channel cell of the RGB cube, its palette index: the nearest entry
    /// (squared RGB distance) to the cell's centre, or the drawing colour that lies in it.
    lut: Vec<u8>,
}

impl Quantizer {
    fn new() -> Quantizer {
        // The drawing colours exactly, 64 greys (anti-aliased dark text on white) and a
        // 5 × 5 × 5 colour cube for the rest (blended edges).
        let mut colours: Vec<[u8; 3]> = vec![[255, 255, 255], [0, 0, 0]];
        let named = [
            TIP_COLOR,
            LINK_COLOR,
            GHOST_COLOR,
            PAYLOAD_COLOR,
            STOP_COLOR,
            HUB_FILL,
            LINK_FILL,
            OUTLINE,
            STRIP_FRAME,
            STRIP_ZERO,
            TEXT_GREY,
        ];
        let exact: Vec<[u8; 3]> = named
            .iter()
            .chain(&STRIP_COLORS)
            .map(|c| [c.0, c.1, c.2])
            .collect();
        colours.extend(&exact);
        colours.extend((0..64).map(|i| {
            let g = (i * 255 / 63) as u8;
            [g, g, g]
        }));
        for r in 0..5 {
            for g in 0..5 {
                for b in 0..5 {
                    colours.push([r * 255 / 4, g * 255 / 4, b * 255 / 4].map(|v| v as u8));
                }
            }
        }
        let mut seen = std::collections::HashSet::new();
        colours.retain(|c| seen.insert(*c));
        colours.truncate(TRANSPARENT as usize);
        let mut palette: Vec<u8> = colours.iter().flatten().copied().collect();
        palette.resize(256 * 3, 0);
        let cell = |c: [u8; 3]| {
            ((c[0] as usize >> 3) << 10) | ((c[1] as usize >> 3) << 5) | (c[2] as usize >> 3)
        };
        let mut lut: Vec<u8> = (0..32 * 32 * 32)
            .map(|i: usize| {
                let centre = [(i >> 10) & 31, (i >> 5) & 31, i & 31].map(|v| (v * 8 + 4) as i32);
                let d = |c: &[u8; 3]| {
                    (0..3)
                        .map(|k| (i32::from(c[k]) - centre[k]).pow(2))
                        .sum::<i32>()
                };
                let mut best = 0;
                for (k, c) in colours.iter().enumerate() {
                    if d(c) < d(&colours[best]) {
                        best = k;
                    }
                }
                best as u8
            })
            .collect();
        for c in [[255, 255, 255], [0, 0, 0]].iter().chain(&exact) {
            lut[cell(*c)] = colours.iter().position(|x| x == c).expect("kept") as u8;
        }
        Quantizer { palette, lut }
    }

    #[inline]
    fn index(&self, p: &[u8]) -> u8 {
        self.lut[((p[0] as usize >> 3) << 10) | ((p[1] as usize >> 3) << 5) | (p[2] as usize >> 3)]
    }
}

fn quantizer() -> &'static Quantizer {
    static Q: std::sync::OnceLock<Quantizer> = std::sync::OnceLock::new();
    Q.get_or_init(Quantizer::new)
}

/// Writes frames that carry only what changed: the rectangle around the pixels whose palette
/// index differs from the previous frame, with the unchanged ones in it transparent (the
/// previous frame is kept under it). The first frame is whole.
struct GifWriter {
    width: usize,
    height: usize,
    /// The previous frame's palette indices (`None` before the first).
    shown: Option<Vec<u8>>,
    next: Vec<u8>,
}

impl GifWriter {
    fn new(width: usize, height: usize) -> GifWriter {
        GifWriter {
            width,
            height,
            shown: None,
            next: vec![0; width * height],
        }
    }

    /// Encodes the RGB frame `rgb` (width × height × 3), shown for 1/[`FPS`] s.
    fn push<W: std::io::Write>(
        &mut self,
        enc: &mut gif::Encoder<W>,
        rgb: &[u8],
    ) -> std::result::Result<(), gif::EncodingError> {
        let q = quantizer();
        for (d, p) in self.next.iter_mut().zip(rgb.chunks_exact(3)) {
            *d = q.index(p);
        }
        let w = self.width;
        let (mut x0, mut x1, mut y0, mut y1) = (w, 0, self.height, 0);
        let buffer: Vec<u8> = match &self.shown {
            None => {
                (x0, x1, y0, y1) = (0, w - 1, 0, self.height - 1);
                self.next.clone()
            }
            Some(prev) => {
                for (y, (a, b)) in prev
                    .chunks_exact(w)
                    .zip(self.next.chunks_exact(w))
                    .enumerate()
                {
                    if let Some(l) = a.iter().zip(b).position(|(p, n)| p != n) {
                        let r = w
                            - 1
                            - a.iter()
                                .zip(b)
                                .rev()
                                .position(|(p, n)| p != n)
                                .expect("one differs");
                        (x0, x1, y0, y1) = (x0.min(l), x1.max(r), y0.min(y), y1.max(y));
                    }
                }
                if x0 > x1 {
                    // Nothing changed: one transparent pixel carries the frame's time.
                    (x0, x1, y0, y1) = (0, 0, 0, 0);
                }
                let mut out = Vec::with_capacity((x1 - x0 + 1) * (y1 - y0 + 1));
                for y in y0..=y1 {
                    let row = y * w;
                    out.extend((x0..=x1).map(|x| {
                        let n = self.next[row + x];
                        if n == prev[row + x] {
                            TRANSPARENT
                        } else {
                            n
                        }
                    }));
                }
                out
            }
        };
        let frame = gif::Frame {
            delay: (100 / FPS) as u16,
            dispose: gif::DisposalMethod::Keep,
            transparent: self.shown.is_some().then_some(TRANSPARENT),
            left: x0 as u16,
            top: y0 as u16,
            width: (x1 - x0 + 1) as u16,
            height: (y1 - y0 + 1) as u16,
            buffer: std::borrow::Cow::Owned(buffer),
            ..gif::Frame::default()
        };
        enc.write_frame(&frame)?;
        match &mut self.shown {
            Some(prev) => prev.copy_from_slice(&self.next),
            None => self.shown = Some(self.next.clone()),
        }
        Ok(())
    }
}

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
    super::with_atomic(path, |tmp| {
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
    super::with_atomic(path, |tmp| {
        let root = BitMapBackend::new(tmp, (WIDTH, HEIGHT)).into_drawing_area();
        m.draw(&root, k).map_err(|e| err(&e))?;
        root.present().map_err(|e| err(&e))
    })?;
    Ok(m.into_animation(path))
}

/// Everything the frames need, computed once: the scene, the frame plan, each frame's poses
/// (and the reference's), the view and the e1 strip.
struct Movie {
    scene: ArmScene,
    plan: FramePlan,
    samples: Vec<usize>,
    magnify: f64,
    frames: Vec<(Vec<StagePose>, Option<Vec<StagePose>>)>,
    view: View,
    strip: Strip,
}

impl Movie {
    fn new(
        scenario: &Scenario,
        columns: &[(String, Vec<f64>)],
        opts: &AnimateOptions,
        source: &str,
    ) -> Result<Movie> {
        let scene = ArmScene::of(scenario);
        let n = scene.n_stages();
        let tr = Track::from_columns(columns, n, source)?;
        let plan = frame_plan(tr.t[0], tr.t[tr.t.len() - 1]);
        let samples: Vec<usize> = plan.times.iter().map(|&t| tr.nearest(t)).collect();
        let peak = tr
            .alpha
            .iter()
            .flatten()
            .fold(0.0f64, |m, a| m.max(a.abs()));
        let magnify = opts.magnify.unwrap_or_else(|| magnification(peak));
        if !(magnify.is_finite() && magnify > 0.0) {
            return Err(Error::Usage(format!(
                "animation: magnification {magnify}: must be a finite number > 0"
            )));
        }
        let zeros = vec![0.0; n];
        let frames: Vec<_> = samples
            .iter()
            .map(|&i| {
                let at = |c: &[Vec<f64>]| -> Vec<f64> { c.iter().map(|s| s[i]).collect() };
                let ghost = scene
                    .has_reference
                    .then(|| scene.poses(&at(&tr.xd), &zeros, 1.0));
                (scene.poses(&at(&tr.theta), &at(&tr.alpha), magnify), ghost)
            })
            .collect();
        let (u, v) = View::axes(&scene.arm);
        let view = fit_view(&scene, &frames, u, v);
        let strip = Strip::new(&tr, plan.times[0], plan.times[plan.times.len() - 1]);
        register_font();
        Ok(Movie {
            scene,
            plan,
            samples,
            magnify,
            frames,
            view,
            strip,
        })
    }

    fn draw(&self, area: &DrawingArea<BitMapBackend, Shift>, k: usize) -> DrawResult {
        let (poses, ghost) = &self.frames[k];
        let label = FrameText {
            t: self.plan.times[k],
            speed: self.plan.speed,
            magnify: self.magnify,
        };
        draw_frame(
            area,
            &self.scene,
            &self.view,
            poses,
            ghost.as_deref(),
            &self.strip,
            &label,
        )
    }

    fn into_animation(self, path: &Path) -> Animation {
        Animation {
            path: path.to_path_buf(),
            plan: self.plan,
            magnify: self.magnify,
            view: self.view,
            samples: self.samples,
        }
    }
}

/// The view that fits every frame's drawing (shapes, segments, ghost, stops, payload) into
/// the arm's panel with a margin, one scale for the whole animation.
fn fit_view(
    scene: &ArmScene,
    frames: &[(Vec<StagePose>, Option<Vec<StagePose>>)],
    u: Vector3<f64>,
    v: Vector3<f64>,
) -> View {
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    let mut add = |p: [f64; 2]| {
        x0 = x0.min(p[0]);
        x1 = x1.max(p[0]);
        y0 = y0.min(p[1]);
        y1 = y1.max(p[1]);
    };
    let proj = |p: Vector3<f64>| [p.dot(&u), p.dot(&v)];
    for (poses, ghost) in frames {
        for (j, p) in poses.iter().enumerate() {
            let (hubs, links) = &scene.outlines[j];
            for o in hubs {
                o.silhouette(&p.hub, &u, &v).into_iter().for_each(&mut add);
            }
            for o in links {
                o.silhouette(&p.link, &u, &v).into_iter().for_each(&mut add);
            }
            add(proj(p.hub.translation.vector));
            add(proj(
                (p.link * nalgebra::Point3::from(scene.link_ends[j])).coords,
            ));
            add(proj(
                (p.undeflected * nalgebra::Point3::from(scene.link_ends[j])).coords,
            ));
        }
        if let Some(g) = ghost {
            add(proj(scene.tip(g)));
        }
        for (stage, o) in &scene.stops {
            let pose = if *stage == 0 {
                Isometry3::identity()
            } else {
                poses[stage - 1].link
            };
            o.silhouette(&pose, &u, &v).into_iter().for_each(&mut add);
        }
        if let Some((j, c, r)) = scene.payload {
            let w = proj((poses[j].link * nalgebra::Point3::from(c)).coords);
            add([w[0] - r, w[1] - r]);
            add([w[0] + r, w[1] + r]);
        }
    }
    if !(x0.is_finite() && y0.is_finite()) {
        (x0, x1, y0, y1) = (-0.5, 0.5, -0.5, 0.5);
    }
    let (w, h) = ((x1 - x0).max(1e-3), (y1 - y0).max(1e-3));
    let margin = 16.0;
    let panel_w = f64::from(WIDTH) - 2.0 * margin;
    let panel_h = f64::from(HEIGHT - STRIP_HEIGHT - HEADER) - 2.0 * margin;
    View {
        u,
        v,
        scale: (panel_w / w).min(panel_h / h),
        centre_m: (0.5 * (x0 + x1), 0.5 * (y0 + y1)),
        centre_px: (
            0.5 * f64::from(WIDTH),
            f64::from(HEADER) + 0.5 * f64::from(HEIGHT - STRIP_HEIGHT - HEADER),
        ),
    }
}

/// The text of a frame's header.
struct FrameText {
    t: f64,
    speed: f64,
    magnify: f64,
}

/// The e1 strip: per stage, per pixel column, the least and largest e1 (deg) of the samples
/// in that column's time span, and the axis range.
struct Strip {
    /// Per stage: (column, min px, max px), in column order.
    columns: Vec<Vec<(i32, i32, i32)>>,
    /// The time at each column's right edge, s.
    t_of_column: Vec<f64>,
    range_deg: (f64, f64),
    x0: i32,
}

const STRIP_LEFT: i32 = 64;
const STRIP_RIGHT: i32 = 14;

impl Strip {
    fn new(tr: &Track, t0: f64, t1: f64) -> Strip {
        let n = tr.y.len();
        let e1: Vec<Vec<f64>> = (0..n)
            .map(|j| {
                tr.y[j]
                    .iter()
                    .zip(&tr.xd[j])
                    .map(|(y, xd)| (y - xd).to_degrees())
                    .collect()
            })
            .collect();
        let (lo, hi) = e1
            .iter()
            .flatten()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &e| {
                (a.min(e), b.max(e))
            });
        let (lo, hi) = super::plot::padded(lo.min(0.0), hi.max(0.0), false);
        let width = WIDTH as i32 - STRIP_LEFT - STRIP_RIGHT;
        let top = (HEIGHT - STRIP_HEIGHT) as f64 + 8.0;
        let bottom = f64::from(HEIGHT) - 22.0;
        let ypx = |e: f64| (bottom - (e - lo) / (hi - lo) * (bottom - top)).round() as i32;
        let span = (t1 - t0).max(1e-12);
        let col_of = |t: f64| (((t - t0) / span) * f64::from(width - 1)).round() as i32;
        let columns = e1
            .iter()
            .map(|e| {
                let mut out: Vec<(i32, i32, i32)> = Vec::new();
                for (i, &v) in e.iter().enumerate() {
                    let c = col_of(tr.t[i]).clamp(0, width - 1);
                    let p = ypx(v);
                    match out.last_mut() {
                        Some(last) if last.0 == c => {
                            last.1 = last.1.min(p);
                            last.2 = last.2.max(p);
                        }
                        _ => out.push((c, p, p)),
                    }
                }
                out
            })
            .collect();
        let t_of_column = (0..width)
            .map(|c| t0 + span * (f64::from(c) + 0.5) / f64::from(width - 1))
            .collect();
        Strip {
            columns,
            t_of_column,
            range_deg: (lo, hi),
            x0: STRIP_LEFT,
        }
    }

    fn draw(&self, area: &DrawingArea<BitMapBackend, Shift>, t: f64) -> DrawResult {
        let width = WIDTH as i32 - STRIP_LEFT - STRIP_RIGHT;
        let top = (HEIGHT - STRIP_HEIGHT) as i32 + 8;
        let bottom = HEIGHT as i32 - 22;
        let (lo, hi) = self.range_deg;
        let ypx = |e: f64| {
            (f64::from(bottom) - (e - lo) / (hi - lo) * f64::from(bottom - top)).round() as i32
        };
        area.draw(&Rectangle::new(
            [(self.x0, top), (self.x0 + width, bottom)],
            STRIP_FRAME.stroke_width(1),
        ))?;
        area.draw(&PathElement::new(
            vec![(self.x0, ypx(0.0)), (self.x0 + width, ypx(0.0))],
            STRIP_ZERO.stroke_width(1),
        ))?;
        let small = (FONT, 13).into_font().color(&TEXT_GREY);
        area.draw(&Text::new(
            format!("{:.3}", hi),
            (4, top - 2),
            small.clone(),
        ))?;
        area.draw(&Text::new(
            format!("{:.3}", lo),
            (4, bottom - 12),
            small.clone(),
        ))?;
        area.draw(&Text::new(
            "e1 = y − xd (deg)".to_string(),
            (self.x0, bottom + 4),
            small.clone(),
        ))?;
        let end = self.t_of_column[self.t_of_column.len() - 1];
        area.draw(&Text::new(
            format!("{end:.1} s"),
            (self.x0 + width - 36, bottom + 4),
            small,
        ))?;
        let last_col = self.t_of_column.partition_point(|&c| c < t) as i32;
        for (j, cols) in self.columns.iter().enumerate() {
            let color = STRIP_COLORS[j % STRIP_COLORS.len()];
            let pts: Vec<(i32, i32)> = cols
                .iter()
                .take_while(|c| c.0 <= last_col)
                .flat_map(|&(c, a, b)| [(self.x0 + c, a), (self.x0 + c, b)])
                .collect();
            if let Some(&p) = pts.last() {
                area.draw(&PathElement::new(pts, color.stroke_width(1)))?;
                area.draw(&Circle::new(p, 2, color.filled()))?;
            }
        }
        Ok(())
    }
}

/// The strip's colours, one per stage: the plots' palette without the tip's vermillion.
const STRIP_COLORS: [RGBColor; 6] = [
    COLORS[0], COLORS[2], COLORS[3], COLORS[4], COLORS[5], COLORS[6],
];

fn polygon_px(view: &View, hull: &[[f64; 2]]) -> Vec<(i32, i32)> {
    hull.iter()
        .map(|p| {
            let (x, y) = (
                view.centre_px.0 + (p[0] - view.centre_m.0) * view.scale,
                view.centre_px.1 - (p[1] - view.centre_m.1) * view.scale,
            );
            (x.round() as i32, y.round() as i32)
        })
        .collect()
}

fn draw_shape(
    area: &DrawingArea<BitMapBackend, Shift>,
    view: &View,
    outline: &Outline,
    pose: &Isometry3<f64>,
    fill: RGBColor,
    edge: RGBColor,
) -> DrawResult {
    let hull = outline.silhouette(pose, &view.u, &view.v);
    let mut px = polygon_px(view, &hull);
    if px.len() >= 3 {
        area.draw(&Polygon::new(px.clone(), fill.filled()))?;
    }
    if let Some(&first) = px.first() {
        px.push(first);
        area.draw(&PathElement::new(px, edge.stroke_width(1)))?;
    }
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn draw_frame(
    area: &DrawingArea<BitMapBackend, Shift>,
    scene: &ArmScene,
    view: &View,
    poses: &[StagePose],
    ghost: Option<&[StagePose]>,
    strip: &Strip,
    text: &FrameText,
) -> DrawResult {
    area.fill(&WHITE)?;
    let pt = |iso: &Isometry3<f64>, p: &Vector3<f64>| {
        view.px(&(iso * nalgebra::Point3::from(*p)).coords)
    };
    let origin = Vector3::zeros();
    // End stops.
    for (stage, o) in &scene.stops {
        let pose = if *stage == 0 {
            Isometry3::identity()
        } else {
            poses[stage - 1].link
        };
        draw_shape(area, view, o, &pose, STOP_COLOR, STOP_COLOR)?;
    }
    // The reference: every link at xd_j, no deflection.
    if let Some(g) = ghost {
        let mut line = vec![view.px(&g[0].hub.translation.vector)];
        for (j, p) in g.iter().enumerate() {
            line.push(pt(&p.link, &origin));
            line.push(pt(&p.link, &scene.link_ends[j]));
        }
        area.draw(&PathElement::new(line, GHOST_COLOR.stroke_width(3)))?;
        area.draw(&Circle::new(
            view.px(&scene.tip(g)),
            7,
            GHOST_COLOR.stroke_width(2),
        ))?;
    }
    for (j, p) in poses.iter().enumerate() {
        let (hubs, links) = &scene.outlines[j];
        for o in hubs {
            draw_shape(area, view, o, &p.hub, HUB_FILL, OUTLINE)?;
        }
        for o in links {
            draw_shape(area, view, o, &p.link, LINK_FILL, OUTLINE)?;
        }
    }
    for (j, p) in poses.iter().enumerate() {
        // Link j, and over it where it would be without deflection.
        area.draw(&PathElement::new(
            vec![pt(&p.link, &origin), pt(&p.link, &scene.link_ends[j])],
            LINK_COLOR.stroke_width(4),
        ))?;
        area.draw(&PathElement::new(
            vec![
                pt(&p.undeflected, &origin),
                pt(&p.undeflected, &scene.link_ends[j]),
            ],
            OUTLINE.stroke_width(1),
        ))?;
        area.draw(&Circle::new(
            view.px(&p.hub.translation.vector),
            4,
            BLACK.filled(),
        ))?;
    }
    if let Some((j, c, r)) = scene.payload {
        let radius = ((r * view.scale).round() as i32).max(5);
        area.draw(&Circle::new(
            pt(&poses[j].link, &c),
            radius,
            PAYLOAD_COLOR.filled(),
        ))?;
    }
    area.draw(&Circle::new(
        view.px(&scene.tip(poses)),
        5,
        TIP_COLOR.filled(),
    ))?;
    // Header: title, clock, magnification, speed.
    let font = (FONT, 16).into_font().color(&BLACK);
    area.draw(&Text::new(scene.title.clone(), (8, 5), font.clone()))?;
    let mut right = format!("t = {:6.2} s", text.t);
    if text.magnify != 1.0 {
        right = format!("α × {}   {right}", fmt_factor(text.magnify));
    }
    if text.speed > 1.05 {
        right = format!("{right}   plays {:.1}× real time", text.speed);
    }
    let w = area.estimate_text_size(&right, &font)?.0 as i32;
    area.draw(&Text::new(right, (WIDTH as i32 - w - 8, 5), font))?;
    strip.draw(area, text.t)
}

/// A magnification factor as printed: an integer without decimals.
fn fmt_factor(k: f64) -> String {
    if k.fract() == 0.0 && k < 1e15 {
        format!("{}", k as u64)
    } else {
        format!("{k}")
    }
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
