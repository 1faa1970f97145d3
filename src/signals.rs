//! The recorded signals, each declared once with its name, meaning and unit (Drake's named
//! vectors): `trajectory.csv`'s header, the plots' labels and the outputs table in
//! `docs/OUTPUTS.md` are all generated from these lists (a test keeps the doc in step).
//!
//! Columns: `t`, then for each stage j = 1…N the [`STAGE_SIGNALS`] as `<name>_j`, then the
//! [`TIP_SIGNALS`]; a single-stage arm (the SRV02) writes the stage's signals under their
//! single-stage names ([`Signal::single`]) and no tip columns, exactly as before chains existed.

use crate::sim::{StageTrace, Trajectory};

/// One recorded per-stage signal.
pub struct Signal {
    /// Column name for stage j of a chain: `<name>_j`.
    pub name: &'static str,
    /// Column name on a single-stage arm.
    pub single: &'static str,
    /// What it is.
    pub doc: &'static str,
    /// SI unit.
    pub unit: &'static str,
    /// Whether it exists only for controllers with sliding surfaces (empty cells otherwise).
    pub surfaces: bool,
    /// The samples in a stage's trace.
    pub get: fn(&StageTrace) -> &[f64],
}

/// The per-stage signals, in column order.
pub const STAGE_SIGNALS: [Signal; 9] = [
    Signal {
        name: "xd",
        single: "xd",
        doc: "reference of the link angle y_j (0 without a reference)",
        unit: "rad",
        surfaces: false,
        get: |s| &s.xd,
    },
    Signal {
        name: "y",
        single: "y",
        doc: "link angle y_j = θ_j + α_j, relative to link j−1 (the SRV02's tip angle)",
        unit: "rad",
        surfaces: false,
        get: |s| &s.y,
    },
    Signal {
        name: "alpha",
        single: "alpha",
        doc: "deflection α_j of the flexible joint",
        unit: "rad",
        surfaces: false,
        get: |s| &s.alpha,
    },
    Signal {
        name: "theta",
        single: "theta",
        doc: "motor (hub) angle θ_j, relative to link j−1",
        unit: "rad",
        surfaces: false,
        get: |s| &s.theta,
    },
    Signal {
        name: "y_dot",
        single: "y_dot",
        doc: "rate of y_j",
        unit: "rad/s",
        surfaces: false,
        get: |s| &s.y_dot,
    },
    Signal {
        name: "theta_dot",
        single: "theta_dot",
        doc: "rate of θ_j",
        unit: "rad/s",
        surfaces: false,
        get: |s| &s.theta_dot,
    },
    Signal {
        name: "u",
        single: "vm",
        doc: "applied (saturated) input held over the next period: armature voltage, or current for a current drive",
        unit: "V or A",
        surfaces: false,
        get: |s| &s.u,
    },
    Signal {
        name: "s1",
        single: "s1",
        doc: "link-loop sliding variable (barrier and sliding-mode controllers)",
        unit: "rad/s",
        surfaces: true,
        get: |s| &s.s1,
    },
    Signal {
        name: "s2",
        single: "s2",
        doc: "motor-loop sliding variable (barrier and sliding-mode controllers)",
        unit: "rad/s",
        surfaces: true,
        get: |s| &s.s2,
    },
];

/// The tip's position, recorded for chains (N > 1).
pub const TIP_SIGNALS: [(&str, &str, &str); 3] = [
    ("tip_x", "tip position, world x", "m"),
    ("tip_y", "tip position, world y", "m"),
    ("tip_z", "tip position, world z", "m"),
];

/// The CSV header's column names for a trajectory.
pub fn columns(traj: &Trajectory) -> Vec<String> {
    let n = traj.stages.len();
    let mut cols = vec!["t".to_string()];
    for j in 0..n {
        for s in &STAGE_SIGNALS {
            cols.push(if n == 1 {
                s.single.to_string()
            } else {
                format!("{}_{}", s.name, j + 1)
            });
        }
    }
    if traj.tip.is_some() {
        cols.extend(TIP_SIGNALS.iter().map(|(n, _, _)| n.to_string()));
    }
    cols
}

/// The outputs table of `docs/OUTPUTS.md`, generated from the lists above.
pub fn markdown_table() -> String {
    let mut s = String::from(
        "| column (N = 1) | column (stage j of N > 1) | meaning | unit |\n|---|---|---|---|\n| `t` | `t` | time | s |\n",
    );
    for g in &STAGE_SIGNALS {
        s.push_str(&format!(
            "| `{}` | `{}_j` | {}{} | {} |\n",
            g.single,
            g.name,
            g.doc,
            if g.surfaces {
                "; empty for other controllers"
            } else {
                ""
            },
            g.unit
        ));
    }
    for (n, d, u) in &TIP_SIGNALS {
        s.push_str(&format!("| – | `{n}` | {d} | {u} |\n"));
    }
    s
}

#[cfg(test)]
mod tests {
    /// `docs/OUTPUTS.md` holds the outputs table exactly as generated from the signal lists, so
    /// the documentation cannot drift from the CSV header (regenerate the table with
    /// `FLEXARM_WRITE_DOCS=1 cargo test --release --lib signals` after changing a signal).
    #[test]
    fn outputs_doc_holds_the_generated_signal_table() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/OUTPUTS.md");
        let doc = std::fs::read_to_string(&path).unwrap();
        let (begin, end) = ("<!-- signals:begin -->\n", "<!-- signals:end -->");
        let (a, b) = (
            doc.find(begin).unwrap() + begin.len(),
            doc.find(end).unwrap(),
        );
        let table = super::markdown_table();
        if std::env::var_os("FLEXARM_WRITE_DOCS").is_some() {
            std::fs::write(&path, format!("{}{table}{}", &doc[..a], &doc[b..])).unwrap();
            return;
        }
        assert_eq!(
            &doc[a..b],
            table,
            "docs/OUTPUTS.md's table is stale: regenerate it"
        );
    }
}
