//! The claim check: the barrier ISMC against each baseline on one scenario and plant, by the
//! stated rules of the report's module doc (lower by more than [`TIE`]; a stopped baseline
//! loses; chattering-free relative to the smoothest linear state feedback).

use std::fmt::Write as _;

use super::tables::fmt_ratio;
use super::{completed, label, metric, Group};
use crate::compare::{CompareSet, RunResult};
use crate::metrics::key_seconds;
use crate::scenario::ControllerSpec;
use crate::text::fmt_num;

/// The barrier ISMC counts as chattering-free if its voltage's total variation per second is at
/// most this many times the smoothest linear design's (module doc). 3 leaves room for the
/// barrier's legitimately faster (but smooth) inner loop; chattering is a factor of 100 or more.
pub const CHATTER_FACTOR: f64 = 3.0;

/// Relative margin below which two values are a tie (not "better").
pub const TIE: f64 = 0.01;

/// `a` is lower than `b` by more than [`TIE`].
pub(super) fn lower(a: f64, b: f64) -> bool {
    a < (1.0 - TIE) * b
}

/// The barrier ISMC against one baseline on one group.
pub(super) struct Pair<'a> {
    pub(super) baseline: &'a RunResult,
    /// Lower rms e1 and lower max|e1| after the transient (module doc of [`super`]).
    pub(super) tracks: bool,
    /// Lower residual vibration.
    pub(super) vibrates: bool,
    /// Lower total variation of Vm.
    pub(super) smoother: bool,
}

/// The claim check of the module doc on one group.
pub(super) struct Verdict<'a> {
    pub(super) barrier: &'a RunResult,
    pub(super) pairs: Vec<Pair<'a>>,
    /// TV(Vm) of the barrier over the smoothest linear design's, and that design's label.
    pub(super) chatter_ratio: Option<(f64, &'a str)>,
}

impl Verdict<'_> {
    /// Tracks better than every baseline.
    pub(super) fn tracking(&self) -> bool {
        self.pairs.iter().all(|p| p.tracks)
    }
    /// Vibrates less than every baseline.
    pub(super) fn vibration(&self) -> bool {
        self.pairs.iter().all(|p| p.vibrates)
    }
    /// Completed, with TV(Vm) at most [`CHATTER_FACTOR`] × the reference design's.
    pub(super) fn chattering_free(&self) -> bool {
        completed(self.barrier) && self.chatter_ratio.is_none_or(|(f, _)| f <= CHATTER_FACTOR)
    }
    /// "holds" (all three parts), "does not hold" (none) or "holds in part".
    pub(super) fn summary(&self) -> &'static str {
        match (self.tracking(), self.vibration(), self.chattering_free()) {
            (true, true, true) => "holds",
            (false, false, false) => "does not hold",
            _ => "holds in part",
        }
    }
}

pub(super) fn is_barrier(set: &CompareSet, r: &RunResult) -> bool {
    matches!(
        set.controllers[r.planned.controller].spec,
        Some(ControllerSpec::BarrierIsmc(_) | ControllerSpec::VectorIsmc(_))
    )
}

fn is_linear(set: &CompareSet, r: &RunResult) -> bool {
    matches!(
        set.controllers[r.planned.controller].spec,
        Some(
            ControllerSpec::Lqr(_)
                | ControllerSpec::PolePlacement(_)
                | ControllerSpec::DecoupledLqr(_)
        )
    )
}

/// Keys of the metrics the claim uses, for a run's thresholds.
pub(super) struct ClaimKeys {
    pub(super) e1_after: String,
    pub(super) alpha_after: String,
    pub(super) residual: String,
}

pub(super) fn claim_keys(r: &RunResult) -> ClaimKeys {
    let c = r.output.metrics.config;
    ClaimKeys {
        e1_after: format!("max_abs_e1_deg_after_{}s", key_seconds(c.e1_after)),
        alpha_after: format!("max_abs_alpha_deg_after_{}s", key_seconds(c.alpha_after)),
        residual: format!(
            "max_abs_alpha_residual_deg_after_{}s",
            key_seconds(c.alpha_after)
        ),
    }
}

/// The chattering index's key.
pub(super) const TV: &str = "vm_total_variation_per_s";

/// The claim check on one group; `None` without a barrier ISMC or without a baseline.
pub(super) fn verdict<'a>(set: &'a CompareSet, g: &Group<'a>) -> Option<Verdict<'a>> {
    let b = *g.runs.iter().find(|r| is_barrier(set, r))?;
    let bases: Vec<&RunResult> = g
        .runs
        .iter()
        .copied()
        .filter(|r| !is_barrier(set, r))
        .collect();
    if bases.is_empty() {
        return None;
    }
    let k = claim_keys(b);
    let ok = completed(b);
    let m = |r: &RunResult, key: &str| metric(r, key).unwrap_or(f64::INFINITY);
    let pairs = bases
        .iter()
        .map(|&o| {
            if !completed(o) {
                return Pair {
                    baseline: o,
                    tracks: ok,
                    vibrates: ok,
                    smoother: ok,
                };
            }
            let better = |key: &str| ok && lower(m(b, key), m(o, key));
            Pair {
                baseline: o,
                tracks: better("rms_e1_deg") && better(&k.e1_after),
                vibrates: better(&k.residual),
                smoother: better(TV),
            }
        })
        .collect();
    let linear: Vec<&RunResult> = bases
        .iter()
        .copied()
        .filter(|r| completed(r) && is_linear(set, r))
        .collect();
    let pool: Vec<&RunResult> = if linear.is_empty() {
        bases.iter().copied().filter(|r| completed(r)).collect()
    } else {
        linear
    };
    let ratio = |a: f64, v: f64| {
        if v > 0.0 {
            a / v
        } else if a > 0.0 {
            f64::INFINITY
        } else {
            1.0
        }
    };
    let chatter_ratio = pool
        .iter()
        .map(|r| (m(r, TV), label(set, r)))
        .min_by(|x, y| x.0.total_cmp(&y.0))
        .map(|(v, who)| (ratio(m(b, TV), v), who));
    Some(Verdict {
        barrier: b,
        pairs,
        chatter_ratio,
    })
}

/// "lower than lqr 0.06066 (8.4×), …; not lower than ismc_sign 7.1e-5 (0.01×)" on `key`, each
/// baseline judged on that metric alone (lower by more than [`TIE`]); a stopped baseline counts
/// as beaten.
pub(super) fn against(set: &CompareSet, v: &Verdict, key: &str) -> String {
    let Some(bv) = metric(v.barrier, key) else {
        return "– (the runs end before this metric's window starts)".into();
    };
    let won = |p: &Pair| match (completed(p.baseline), metric(p.baseline, key)) {
        (true, Some(x)) => completed(v.barrier) && lower(bv, x),
        _ => completed(v.barrier),
    };
    let item = |p: &Pair| match (completed(p.baseline), metric(p.baseline, key)) {
        (true, Some(x)) => format!(
            "{} {} ({})",
            label(set, p.baseline),
            fmt_num(x),
            fmt_ratio(x, bv)
        ),
        _ => format!("{} (stopped)", label(set, p.baseline)),
    };
    let wins: Vec<String> = v.pairs.iter().filter(|p| won(p)).map(item).collect();
    let losses: Vec<String> = v.pairs.iter().filter(|p| !won(p)).map(item).collect();
    let mut s = format!("{} ", fmt_num(bv));
    if !wins.is_empty() {
        let _ = write!(s, "— lower than {}", wins.join(", "));
    }
    if !losses.is_empty() {
        let _ = write!(
            s,
            "{}not lower than {}",
            if wins.is_empty() { "— " } else { "; " },
            losses.join(", ")
        );
    }
    s
}

/// "yes" / "no".
pub(super) fn mark(ok: bool) -> &'static str {
    if ok {
        "yes"
    } else {
        "no"
    }
}

#[cfg(test)]
mod tests {
    use super::super::ranking::ranks;
    use super::super::test_support::{barrier, lqr, pid, run, set, Claimed};
    use super::super::{groups, Group};
    use super::*;

    /// The one group of `results` (all on one scenario and plant).
    fn group<'a>(set: &'a CompareSet, results: &'a [RunResult]) -> Group<'a> {
        let mut gs = groups(set, results);
        assert_eq!(gs.len(), 1);
        gs.remove(0)
    }

    /// Ranks by hand: values 3, 1, 1 and a stopped run with the best value 0.5 rank 3, 1, 1, 4
    /// (ties share the better rank, the next rank skips; a stopped run ranks after every
    /// completed one whatever its value).
    #[test]
    fn ranks_share_ties_and_put_stopped_runs_last() {
        let s = set(&[barrier(), lqr(), pid(), lqr()], &["a"]);
        let rs = [
            run("a", 0, Claimed::all(3.0), false),
            run("a", 1, Claimed::all(1.0), false),
            run("a", 2, Claimed::all(1.0), false),
            run("a", 3, Claimed::all(0.5), true),
        ];
        let g = group(&s, &rs);
        assert_eq!(ranks(&g.runs, "rms_e1_deg"), vec![3, 1, 1, 4]);
    }

    /// "Lower" needs a margin of more than 1 %: 0.995 against 1 is a tie, 0.989 a win, and
    /// tracking needs both tracking metrics lower (rms lower by 5 % with max|e1| tied is not
    /// "tracks better").
    #[test]
    fn a_difference_within_one_percent_is_a_tie() {
        assert!(!lower(0.995, 1.0) && !lower(1.0, 1.0) && lower(0.989, 1.0));
        let s = set(&[barrier(), lqr()], &["a"]);
        let case = |b: Claimed, o: Claimed| {
            let rs = vec![run("a", 0, b, false), run("a", 1, o, false)];
            let g = group(&s, &rs);
            let v = verdict(&s, &g).expect("barrier and a baseline");
            let p = &v.pairs[0];
            (p.tracks, p.vibrates, p.smoother)
        };
        let one = Claimed::all(1.0);
        assert_eq!(case(one, Claimed::all(1.005)), (false, false, false));
        assert_eq!(case(one, Claimed::all(1.02)), (true, true, true));
        let rms_only = Claimed {
            rms_e1: 0.95,
            ..one
        };
        assert_eq!(case(rms_only, one), (false, false, false));
    }

    /// A baseline that stopped early loses every comparison, even with better numbers; a barrier
    /// ISMC that stopped wins none and is not chattering-free, so the claim does not hold.
    #[test]
    fn a_stopped_baseline_loses_and_a_stopped_barrier_wins_nothing() {
        let s = set(&[barrier(), lqr()], &["a"]);
        let rs = vec![
            run("a", 0, Claimed::all(1.0), false),
            run("a", 1, Claimed::all(0.1), true),
        ];
        let g = group(&s, &rs);
        let v = verdict(&s, &g).unwrap();
        let p = &v.pairs[0];
        assert!(p.tracks && p.vibrates && p.smoother);
        assert!(v.tracking() && v.vibration());
        let rs = vec![
            run("a", 0, Claimed::all(0.1), true),
            run("a", 1, Claimed::all(1.0), false),
        ];
        let g = group(&s, &rs);
        let v = verdict(&s, &g).unwrap();
        assert!(!v.tracking() && !v.vibration() && !v.chattering_free());
        assert_eq!(v.summary(), "does not hold");
    }

    /// The claim on metrics with a known answer. The barrier ISMC at 1 on every metric against
    /// LQR at 2 and PID at 4 (TV 1 → ratio against the smoothest linear design, LQR: ½):
    /// "holds". With TV(barrier) = 5.8 against LQR's 2 the ratio is 2.9 ≤ 3: still
    /// chattering-free (but not smoother); at 6.2 (3.1×) it chatters: "holds in part". With no
    /// linear design in the set the reference is the smoothest baseline (PID, TV 4). Without a
    /// baseline there is no verdict.
    #[test]
    fn the_claim_holds_only_when_every_part_does() {
        let s = set(&[barrier(), lqr(), pid()], &["a"]);
        let with = |b: Claimed| {
            let rs = vec![
                run("a", 0, b, false),
                run("a", 1, Claimed::all(2.0), false),
                run("a", 2, Claimed::all(4.0), false),
            ];
            let g = group(&s, &rs);
            let v = verdict(&s, &g).unwrap();
            (
                v.summary(),
                v.tracking(),
                v.vibration(),
                v.chattering_free(),
                v.chatter_ratio.map(|(r, who)| (r, who.to_string())),
            )
        };
        let one = Claimed::all(1.0);
        let (summary, t, vib, c, ratio) = with(one);
        assert_eq!((summary, t, vib, c), ("holds", true, true, true));
        assert_eq!(ratio, Some((0.5, "lqr".to_string())));
        let (summary, .., c, ratio) = with(Claimed { tv: 5.8, ..one });
        assert_eq!((summary, c), ("holds", true));
        assert!((ratio.unwrap().0 - 2.9).abs() < 1e-12);
        let (summary, t, vib, c, _) = with(Claimed { tv: 6.2, ..one });
        assert_eq!((summary, t, vib, c), ("holds in part", true, true, false));
        let (summary, t, ..) = with(Claimed { rms_e1: 3.0, ..one });
        assert_eq!((summary, t), ("holds in part", false));
        let (summary, ..) = with(Claimed {
            rms_e1: 5.0,
            e1_after: 5.0,
            residual: 5.0,
            tv: 20.0,
        });
        assert_eq!(summary, "does not hold");

        let no_linear = set(&[barrier(), pid()], &["a"]);
        let rs = vec![
            run("a", 0, Claimed { tv: 10.0, ..one }, false),
            run("a", 1, Claimed::all(4.0), false),
        ];
        let g = group(&no_linear, &rs);
        let v = verdict(&no_linear, &g).unwrap();
        assert_eq!(v.chatter_ratio, Some((2.5, "pid")));

        let alone = set(&[barrier()], &["a"]);
        let rs = vec![run("a", 0, one, false)];
        assert!(verdict(&alone, &group(&alone, &rs)).is_none());
    }
}
