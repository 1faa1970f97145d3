//! What each subcommand of `flexarm` does once its arguments are parsed (the argument
//! definitions and the dispatch are in the parent module).

use super::*;

/// `flexarm evaluate`.
pub(super) fn run_evaluate(
    suite: &str,
    controller: Option<&str>,
    controller_file: Option<&std::path::Path>,
    label: Option<&str>,
    recompute: bool,
    baselines_only: bool,
    common: &Common,
) -> Result<ExitCode> {
    use flexarm::leaderboard::{self, Contender, Law, Suite};
    let suite = if suite.ends_with(".toml") || std::path::Path::new(suite).exists() {
        Suite::from_file(std::path::Path::new(suite))?
    } else {
        Suite::builtin(suite)?
    };
    let contenders = match (controller, controller_file) {
        _ if baselines_only => vec![],
        (Some(kind), _) => {
            let mut t = toml::Table::new();
            t.insert("kind".into(), toml::Value::String(kind.to_string()));
            vec![Contender {
                label: label.unwrap_or(kind).to_string(),
                law: Law::Table(toml::Value::Table(t)),
            }]
        }
        (None, Some(file)) => {
            let text = std::fs::read_to_string(file)
                .map_err(|e| Error::Usage(format!("{}: {e}", file.display())))?;
            let doc: toml::Table = toml::from_str(&text).map_err(|e| {
                flexarm::scenario::toml_error(&text, &file.display().to_string(), &e)
            })?;
            let Some(table) = doc.get("controller").filter(|v| v.is_table()) else {
                return Err(Error::Usage(format!(
                    "{}: no [controller] table; write one as in a scenario file (kind = \"…\" and its gains)",
                    file.display()
                )));
            };
            vec![Contender {
                label: label
                    .map(str::to_string)
                    .unwrap_or_else(|| flexarm::text::file_stem(file)),
                law: Law::Table(table.clone()),
            }]
        }
        (None, None) => {
            return Err(Error::Usage(
                "give --controller KIND, --controller-file FILE or --baselines-only".into(),
            ))
        }
    };
    let dir = common.out.join(format!("leaderboard-{}", suite.spec.name));
    let runs = (suite.spec.tasks.len() * suite.spec.plants.len()) as u64
        * suite.spec.seeds
        * (contenders.len() as u64
            + if recompute {
                suite.spec.baseline.len() as u64
            } else {
                0
            });
    let bar = flexarm::progress::bar(runs, !common.quiet, "{bar:40} {pos}/{len} runs {elapsed}");
    let t0 = std::time::Instant::now();
    // With --baselines-only there are no contenders and the baselines are recomputed.
    let (rows, files) =
        leaderboard::evaluate(&suite, &contenders, recompute, &dir, &|_, _| bar.inc(1))?;
    bar.finish_and_clear();
    println!("| rank | controller | score | failures |\n|---:|---|---:|---:|");
    for (rank, r) in &rows {
        println!(
            "| {rank} | {}{} | {:.4} | {} |",
            r.label,
            if r.baseline { " *" } else { "" },
            r.score(),
            r.failures()
        );
    }
    println!(
        "\n{} run(s) in {:.1} s; * a baseline; written: {}",
        runs,
        t0.elapsed().as_secs_f64(),
        listed(&files)
    );
    Ok(ExitCode::SUCCESS)
}

pub(super) fn run_arm(
    spec: Option<&std::path::Path>,
    preset: Option<PresetChoice>,
    stages: Option<usize>,
    plane: Option<PlaneChoice>,
    print_spec: bool,
    common: &Common,
) -> Result<ExitCode> {
    use flexarm::model::generate::{render, ArmInput, Plane, Preset};
    if preset != Some(PresetChoice::Chain) && (stages.is_some() || plane.is_some()) {
        return Err(Error::Usage(
            "--stages and --plane apply only to --preset chain".into(),
        ));
    }
    let input = match (spec, preset) {
        (Some(p), _) => ArmInput::File(p),
        (None, Some(PresetChoice::Srv02)) => ArmInput::Preset(Preset::Srv02),
        (None, Some(PresetChoice::Quanser2dsfl)) => ArmInput::Preset(Preset::Quanser2dsfl),
        (None, Some(PresetChoice::Chain)) => ArmInput::Preset(Preset::Chain {
            stages: stages.unwrap_or(4),
            plane: match plane {
                Some(PlaneChoice::Vertical) => Plane::Vertical,
                _ => Plane::Horizontal,
            },
        }),
        (None, None) => {
            return Err(Error::Usage(
                "give an arm spec file or --preset (see flexarm arm --help)".into(),
            ))
        }
    };
    let text = render(&input, print_spec)?;
    // `--out` is the global option, whose default is the results folder: left at it, write to
    // standard output.
    if common.out == std::path::Path::new("results") {
        print!("{text}");
    } else {
        write_atomic(&common.out, text.as_bytes())?;
        eprintln!("written: {}", common.out.display());
    }
    Ok(ExitCode::SUCCESS)
}

pub(super) fn run_animate(
    folders: &[PathBuf],
    magnify: Option<f64>,
    frame: Option<f64>,
) -> Result<ExitCode> {
    if let Some(k) = magnify.filter(|k| !(k.is_finite() && *k > 0.0)) {
        return Err(Error::Usage(format!(
            "--magnify {k}: give a factor > 0 (1 draws the deflections as they are)"
        )));
    }
    if let Some(t) = frame.filter(|t| !t.is_finite()) {
        return Err(Error::Usage(format!(
            "--frame {t}: give a time in seconds within the run"
        )));
    }
    use flexarm::report::animate::{animate_folder, frame_of_folder, AnimateOptions};
    let opts = AnimateOptions { magnify };
    for dir in folders {
        let start = std::time::Instant::now();
        let a = match frame {
            Some(t) => frame_of_folder(dir, t, &opts)?,
            None => animate_folder(dir, &opts)?,
        };
        let what = match frame {
            Some(_) => "one frame".to_string(),
            None => format!("{} frames", a.plan.times.len()),
        };
        println!(
            "written: {} ({what}, α × {}, {:.1} s)",
            a.path.display(),
            a.magnify,
            start.elapsed().as_secs_f64()
        );
    }
    Ok(ExitCode::SUCCESS)
}

pub(super) fn run_analyze(
    scenario: &str,
    vary: Option<&str>,
    along: Option<usize>,
    bands: Option<f64>,
    arms: &Arc<ArmCache>,
    common: &Common,
) -> Result<ExitCode> {
    use flexarm::analysis::{analyze, BandRule, Options, Vary};
    let path = std::path::Path::new(scenario);
    let sc = if path.exists() {
        Scenario::from_file_in(path, arms)?
    } else if scenario.ends_with(".toml") {
        return Err(Error::Usage(format!(
            "{scenario}: no such scenario file (give a .toml file or a built-in name)"
        )));
    } else {
        Scenario::builtin(scenario)?
    };
    let opts = Options {
        vary: vary.map(Vary::parse).transpose()?,
        along,
    };
    let a = analyze(&sc, &opts)?;
    // The band rule before anything is written, so that a refused --bands writes nothing.
    let rule = bands
        .map(|delta| {
            flexarm::analysis::bands(
                &sc,
                &BandRule {
                    delta,
                    ..BandRule::default()
                },
            )
        })
        .transpose()?;
    let base = if common.out == std::path::Path::new("results") {
        common.out.join("analyze")
    } else {
        common.out.clone()
    };
    let dir = base.join(&sc.spec.name);
    a.write(&dir)?;
    if let Some(b) = &rule {
        let path = dir.join("bands.md");
        flexarm::report::write_atomic(&path, b.markdown().as_bytes())?;
        println!(
            "{}: bands for ±{} stiffness: {}; written: {}",
            sc.spec.name,
            delta_pct(b.rule.delta),
            b.summary(),
            path.display()
        );
        if !b.linear_stable {
            eprintln!(
                "note: {}",
                flexarm::analysis::UNSTABLE_NOTE.trim().replace("**", "")
            );
        }
    }
    println!(
        "{}: {} ({} loop), margin {:+.4e}; written: {}",
        sc.spec.name,
        a.overall().name(),
        a.form.name(),
        a.points
            .iter()
            .map(|p| p.margin(a.form))
            .fold(f64::NEG_INFINITY, f64::max),
        dir.display()
    );
    Ok(ExitCode::SUCCESS)
}

pub(super) fn run_validate(opts: &ValidateOptions, common: &Common) -> Result<ExitCode> {
    let v = validate::run(opts)?;
    let command = std::env::args()
        .map(|a| if a.contains(' ') { format!("'{a}'") } else { a })
        .collect::<Vec<_>>()
        .join(" ");
    let files = validate::write(&v, &common.out.join("validate"), &command)?;
    println!("{}", validate::report_md(&v, &command));
    println!("written: {}", listed(&files));
    Ok(ExitCode::SUCCESS)
}

/// Paths joined by ", " for a "written: …" line.
pub(super) fn listed(files: &[PathBuf]) -> String {
    files
        .iter()
        .map(|f| f.display().to_string())
        .collect::<Vec<_>>()
        .join(", ")
}

pub(super) fn run_compare(
    files: &[PathBuf],
    set: Option<&std::path::Path>,
    plant: PlantChoice,
    duration: Option<f64>,
    animate: bool,
    arms: &Arc<ArmCache>,
    common: &Common,
) -> Result<ExitCode> {
    let plants = plant.kinds().to_vec();
    // A set file given as the only positional argument is the set (`flexarm compare SET.toml`).
    let (set_path, files): (Option<&std::path::Path>, &[PathBuf]) = match (set, files) {
        (None, [f]) if compare::is_set_file(f) => (Some(f.as_path()), &[]),
        _ => (set, files),
    };
    let mut set = match set_path {
        Some(p) => CompareSet::from_file_in(p, arms)?,
        None => CompareSet::embedded_in(arms)?,
    };
    if !files.is_empty() {
        let files = collect_files(files)?;
        if files.is_empty() {
            return Err(Error::Usage(
                "no scenario files found (give .toml files or folders holding them)".into(),
            ));
        }
        set = set.with_scenarios(
            files
                .iter()
                .map(|f| Scenario::from_file_in(f, arms))
                .collect::<Result<Vec<_>>>()?,
        )?;
    }
    let opts = CompareOptions {
        plants,
        duration,
        progress: !common.quiet,
        plots: !common.no_plots,
    };
    let start = std::time::Instant::now();
    let (results, files) = compare::compare(&set, &common.out, &opts)?;
    if animate {
        let gifs = compare::animate_runs(&common.out.join("compare"), &set, &results)?;
        eprintln!(
            "animations: {} arm.gif under {}",
            gifs.len(),
            common.out.join("compare").join("runs").display()
        );
    }
    let stopped: Vec<String> = results
        .iter()
        .filter_map(|r| {
            r.output
                .stopped
                .as_ref()
                .map(|e| format!("{} ({}): {e}", r.planned.run.spec.name, r.planned.plant))
        })
        .collect();
    for n in &stopped {
        eprintln!("note: run stopped early: {n}");
    }
    let report = files
        .iter()
        .find(|f| f.ends_with("report.md"))
        .cloned()
        .unwrap_or_default();
    println!(
        "{} runs in {:.1} s; report: {}",
        results.len(),
        start.elapsed().as_secs_f64(),
        report.display()
    );
    Ok(ExitCode::SUCCESS)
}

pub(super) fn run_sweep(
    args: &SweepArgs,
    arms: &Arc<ArmCache>,
    common: &Common,
) -> Result<ExitCode> {
    use flexarm::sweep::{self, Sweep, SweepOptions};
    let start = std::time::Instant::now();
    let outcome = match (&args.merge, &args.file) {
        (Some(SweepCommand::Merge { dirs }), _) => {
            let outcome = sweep::merge(dirs, &common.out, !common.no_plots)?;
            // Merging runs nothing: no time to report.
            println!(
                "merged {} shard folder(s): {} cases ({} not ok); results: {}",
                dirs.len(),
                outcome.rows,
                outcome.not_ok,
                outcome.dir.display()
            );
            return Ok(ExitCode::SUCCESS);
        }
        (None, Some(file)) => {
            if !file.is_file() {
                return Err(Error::Usage(format!(
                    "sweep: {}: no such file; give a sweep file (TOML, e.g. scenarios/sweeps/short_cases.toml)",
                    file.display()
                )));
            }
            let sw = Sweep::from_file_in(file, arms)?;
            let opts = SweepOptions {
                shard: args
                    .shard
                    .as_deref()
                    .map(sweep::run::parse_shard)
                    .transpose()?,
                keep_trajectories: args.keep_trajectories,
                max_total_ticks: args
                    .max_total_ticks
                    .unwrap_or(sweep::DEFAULT_MAX_TOTAL_TICKS),
                progress: !common.quiet,
                plots: !common.no_plots,
                resume: args.resume,
            };
            let dir = sweep::run::output_dir(&common.out, &sw.spec.name, opts.shard);
            for t in sweep::partial::stale_temp_dirs(&dir) {
                eprintln!(
                    "note: {}: a temporary folder left by an interrupted write of {} (by an older flexarm, or a merge); it cannot be resumed: remove it (rm -r {})",
                    t.display(),
                    dir.display(),
                    t.display()
                );
            }
            let outcome = sweep::run::run(&sw, &common.out, &opts)?;
            if outcome.resumed > 0 {
                println!(
                    "resumed: {} of {} cases were done, {} run now",
                    outcome.resumed,
                    outcome.rows,
                    outcome.rows - outcome.resumed
                );
            }
            outcome
        }
        (None, None) => {
            return Err(Error::Usage(
                "sweep: give a sweep file or `merge DIR...`".into(),
            ))
        }
    };
    println!(
        "{} cases ({} not ok) in {:.1} s; results: {}",
        outcome.rows,
        outcome.not_ok,
        start.elapsed().as_secs_f64(),
        outcome.dir.display()
    );
    Ok(ExitCode::SUCCESS)
}

pub(super) fn run_and_report(
    scenarios: &[Scenario],
    animate: Animate,
    common: &Common,
) -> Result<ExitCode> {
    let opts = BatchOptions {
        progress: !common.quiet,
        plots: common.no_plots.then_some(false),
        animate,
    };
    let items = run_batch(scenarios, &common.out, &opts)?;
    let rows: Vec<_> = items.iter().map(|i| i.row.clone()).collect();
    let table = summary_table(&rows);
    write_atomic(
        &common.out.join("summary.md"),
        format!("# flexarm summary\n\n{table}").as_bytes(),
    )?;
    println!("{table}");
    let mut failed = false;
    for i in &items {
        for n in &i.notes {
            eprintln!("note: {n}");
        }
        failed |= i.output.stopped.is_some();
    }
    println!("results: {}/<scenario>[-<plant>]/ (scenario.toml, trajectory.csv, metrics.json, *.png); table: {}", common.out.display(), common.out.join("summary.md").display());
    Ok(if failed {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}

/// δ as a percentage for messages ("20 %").
fn delta_pct(delta: f64) -> String {
    format!("{} %", 100.0 * delta)
}
