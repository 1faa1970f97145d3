//! `flexarm`: run the paper's experiments and any scenario file on the SRV02 rotary flexible
//! joint. With no arguments it runs the embedded default scenarios (the paper's scenarios I and
//! II) into `results/`.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand, ValueEnum};

use flexarm::app::{run_batch, BatchOptions};
use flexarm::compare::{self, CompareOptions, CompareSet};
use flexarm::report::{summary_table, write_atomic};
use flexarm::scenario::PlantKind;
use flexarm::scenario::{collect_files, Scenario};
use flexarm::{Error, Result};

#[derive(Parser)]
#[command(
    name = "flexarm",
    version,
    about = "Benchmark suite for flexible-joint robot control: the Quanser SRV02 rotary flexible joint under the paper's barrier ISMC + SMD",
    long_about = "Benchmark suite for flexible-joint robot control.\n\n\
With no subcommand, runs the paper's two experiments (scenario I: smoothed sine; scenario II: \
prefiltered square; both with TL = 0.35 sin(0.63 t) and the paper's gains) from the scenarios \
embedded in the binary, writes every result under results/, and prints a summary table.\n\n\
Outputs per run, under <out>/<scenario name>/: scenario.toml (resolved, every default filled in), \
trajectory.csv (SI units: s, rad, rad/s, V), metrics.json (angles in degrees), and PNG plots.\n\n\
Exit codes: 0 success; 1 a run failed (non-finite state, barrier stop, I/O); 2 bad input (scenario, URDF, usage)."
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    #[command(flatten)]
    common: Common,
}

#[derive(Args, Clone)]
struct Common {
    /// Folder for the results (created if missing).
    #[arg(long, short, global = true, default_value = "results")]
    out: PathBuf,
    /// Do not write PNG plots (faster; CSV and JSON are still written).
    #[arg(long, global = true)]
    no_plots: bool,
    /// No progress bars.
    #[arg(long, short, global = true)]
    quiet: bool,
    /// Worker threads for parallel runs (default: one per core).
    #[arg(long, short = 'j', global = true)]
    jobs: Option<usize>,
}

#[derive(Subcommand)]
enum Command {
    /// Run scenario files (TOML; a folder runs every *.toml in it).
    #[command(long_about = "Run scenario files (TOML). A folder runs every *.toml in it, sorted by name. \
All files are parsed and checked before any run starts: a bad file stops with exit code 2 and an \
error naming the file, the field and what is allowed. Runs go in parallel; each writes \
<out>/<name>/{scenario.toml, trajectory.csv, metrics.json, *.png}. See scenarios/README.md for every field.")]
    Run {
        /// Scenario files or folders.
        #[arg(required = true)]
        scenarios: Vec<PathBuf>,
    },
    /// Run every controller on every scenario and write a comparison report.
    #[command(
        long_about = "Run every controller of a comparison set on every scenario, in parallel, and write <out>/compare/report.md (what was compared, on what, how tuned; per scenario a metrics table, a ranking and the check of the paper's claim; what won), the tables as CSV, one overlay PNG per scenario and plant (e1, α, Vm; whole run and zoomed after the transient) and each run's resolved scenario and metrics under <out>/compare/runs/.

Default: the embedded set scenarios/compare/compare_paper.toml — the barrier ISMC, LQR, pole placement, PID, classical ISMC (sign and boundary layer) and super-twisting ISMC on the paper's sine and square, nominal and ±20 % stiffness, with the disturbance (42 runs of 20 s at the paper's 1e-5 s; about a minute on 2 cores). Scenario files given on the command line replace the set's scenarios (their own [controller] is ignored); --set names another set file.

Every run keeps its scenario's period: the comparison is at one timing for all controllers. --duration shortens every run.

Exit codes: 0 the comparison ran (a controller that diverges is a result, reported in the tables); 1 I/O failure; 2 bad input."
    )]
    Compare {
        /// Scenario files or folders (default: the set's scenarios).
        scenarios: Vec<PathBuf>,
        /// A comparison set file: `scenarios = [...]` and `[[controllers]]` tables (default: the embedded
        /// scenarios/compare/compare_paper.toml).
        #[arg(long)]
        set: Option<PathBuf>,
        /// Plant(s) to run on.
        #[arg(long, value_enum, default_value_t = PlantArg::Analytic)]
        plant: PlantArg,
        /// Simulated time of every run, s (overrides the scenarios' timing.duration_s; the period is kept).
        #[arg(long)]
        duration: Option<f64>,
    },
}

/// `--plant`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum PlantArg {
    Analytic,
    Rapier,
    Both,
}

impl PlantArg {
    /// The plants to run, in order. The multibody plant is added by the rapier work: replace the
    /// error below with `PlantKind::Rapier`.
    fn plants(self) -> Result<Vec<PlantKind>> {
        let rapier = || -> Result<PlantKind> {
            Err(Error::Usage("--plant rapier: the rapier plant is not part of this build yet; use --plant analytic".into()))
        };
        Ok(match self {
            PlantArg::Analytic => vec![PlantKind::Analytic],
            PlantArg::Rapier => vec![rapier()?],
            PlantArg::Both => vec![PlantKind::Analytic, rapier()?],
        })
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match real_main(cli) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code() as u8)
        }
    }
}

fn real_main(cli: Cli) -> Result<ExitCode> {
    if let Some(j) = cli.common.jobs {
        rayon::ThreadPoolBuilder::new()
            .num_threads(j.max(1))
            .build_global()
            .map_err(|e| Error::Usage(format!("--jobs {j}: {e}")))?;
    }
    if let Some(Command::Compare { scenarios, set, plant, duration }) = &cli.command {
        return run_compare(scenarios, set.as_deref(), *plant, *duration, &cli.common);
    }
    let scenarios = match &cli.command {
        None => Scenario::embedded(),
        Some(Command::Compare { .. }) => unreachable!("handled above"),
        Some(Command::Run { scenarios }) => {
            let files = collect_files(scenarios)?;
            if files.is_empty() {
                return Err(Error::Usage("no scenario files found (give .toml files or folders holding them)".into()));
            }
            files.iter().map(|f| Scenario::from_file(f)).collect::<Result<Vec<_>>>()?
        }
    };
    let mut names = std::collections::HashSet::new();
    for s in &scenarios {
        if !names.insert(&s.spec.name) {
            return Err(Error::Usage(format!("two scenarios share the name '{}' and would write the same folder; rename one", s.spec.name)));
        }
    }
    run_and_report(&scenarios, &cli.common)
}

fn run_compare(files: &[PathBuf], set: Option<&std::path::Path>, plant: PlantArg, duration: Option<f64>, common: &Common) -> Result<ExitCode> {
    let plants = plant.plants()?;
    let mut set = match set {
        Some(p) => CompareSet::from_file(p)?,
        None => CompareSet::embedded()?,
    };
    if !files.is_empty() {
        let files = collect_files(files)?;
        if files.is_empty() {
            return Err(Error::Usage("no scenario files found (give .toml files or folders holding them)".into()));
        }
        set = set.with_scenarios(files.iter().map(|f| Scenario::from_file(f)).collect::<Result<Vec<_>>>()?)?;
    }
    let opts = CompareOptions { plants, duration, progress: !common.quiet, plots: !common.no_plots };
    let start = std::time::Instant::now();
    let (results, files) = compare::compare(&set, &common.out, &opts)?;
    let stopped: Vec<String> =
        results.iter().filter_map(|r| r.output.stopped.as_ref().map(|e| format!("{} ({}): {e}", r.planned.run.spec.name, r.planned.plant))).collect();
    for n in &stopped {
        eprintln!("note: run stopped early: {n}");
    }
    let report = files.iter().find(|f| f.ends_with("report.md")).cloned().unwrap_or_default();
    println!("{} runs in {:.1} s; report: {}", results.len(), start.elapsed().as_secs_f64(), report.display());
    Ok(ExitCode::SUCCESS)
}

fn run_and_report(scenarios: &[Scenario], common: &Common) -> Result<ExitCode> {
    let opts = BatchOptions { progress: !common.quiet, plots: common.no_plots.then_some(false) };
    let items = run_batch(scenarios, &common.out, &opts)?;
    let rows: Vec<_> = items.iter().map(|i| i.row.clone()).collect();
    let table = summary_table(&rows);
    write_atomic(&common.out.join("summary.md"), format!("# flexarm summary\n\n{table}").as_bytes())?;
    println!("{table}");
    let mut failed = false;
    for i in &items {
        for n in &i.notes {
            eprintln!("note: {n}");
        }
        failed |= i.output.stopped.is_some();
    }
    println!("results: {}/<scenario>/ (scenario.toml, trajectory.csv, metrics.json, *.png); table: {}", common.out.display(), common.out.join("summary.md").display());
    Ok(if failed { ExitCode::from(1) } else { ExitCode::SUCCESS })
}
