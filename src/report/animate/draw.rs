//! Drawing one frame: the movie's precomputed poses, the view fitted to the arm, the shapes,
//! the text and the e1 strip (the module doc of [`super`]).

use super::*;

/// Everything the frames need, computed once: the scene, the frame plan, each frame's poses
/// (and the reference's), the view and the e1 strip.
pub(super) struct Movie {
    scene: ArmScene,
    pub(super) plan: FramePlan,
    samples: Vec<usize>,
    magnify: f64,
    pub(super) frames: Vec<(Vec<StagePose>, Option<Vec<StagePose>>)>,
    view: View,
    strip: Strip,
}

impl Movie {
    pub(super) fn new(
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

    pub(super) fn draw(&self, area: &DrawingArea<BitMapBackend, Shift>, k: usize) -> DrawResult {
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

    pub(super) fn into_animation(self, path: &Path) -> Animation {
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
pub(super) fn fit_view(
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
pub(super) struct FrameText {
    t: f64,
    speed: f64,
    magnify: f64,
}

/// The e1 strip: per stage, per pixel column, the least and largest e1 (deg) of the samples
/// in that column's time span, and the axis range.
pub(super) struct Strip {
    /// Per stage: (column, min px, max px), in column order.
    columns: Vec<Vec<(i32, i32, i32)>>,
    /// The time at each column's right edge, s.
    t_of_column: Vec<f64>,
    range_deg: (f64, f64),
    x0: i32,
}

pub(super) const STRIP_LEFT: i32 = 64;
pub(super) const STRIP_RIGHT: i32 = 14;

impl Strip {
    pub(super) fn new(tr: &Track, t0: f64, t1: f64) -> Strip {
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
        let (lo, hi) = crate::report::plot::padded(lo.min(0.0), hi.max(0.0), false);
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

    pub(super) fn draw(&self, area: &DrawingArea<BitMapBackend, Shift>, t: f64) -> DrawResult {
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
pub(super) const STRIP_COLORS: [RGBColor; 6] = [
    COLORS[0], COLORS[2], COLORS[3], COLORS[4], COLORS[5], COLORS[6],
];

pub(super) fn polygon_px(view: &View, hull: &[[f64; 2]]) -> Vec<(i32, i32)> {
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

pub(super) fn draw_shape(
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
pub(super) fn draw_frame(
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
pub(super) fn fmt_factor(k: f64) -> String {
    if k.fract() == 0.0 && k < 1e15 {
        format!("{}", k as u64)
    } else {
        format!("{k}")
    }
}
