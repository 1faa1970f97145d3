//! `flexarm`: run the paper's experiments and any scenario file on the SRV02 rotary flexible
//! joint. With no arguments it runs the embedded default scenarios (the paper's scenarios I and
//! II) into `results/`.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand};

use flexarm::app::{run_batch, BatchOptions};
use flexarm::report::{summary_table, write_atomic};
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
    #[command(
        long_about = "Run scenario files (TOML). A folder runs every *.toml in it, sorted by name. \
All files are parsed and checked before any run starts: a bad file stops with exit code 2 and an \
error naming the file, the field and what is allowed. Runs go in parallel; each writes \
<out>/<name>/{scenario.toml, trajectory.csv, metrics.json, *.png}. See scenarios/README.md for every field."
    )]
    Run {
        /// Scenario files or folders.
        #[arg(required = true)]
        scenarios: Vec<PathBuf>,
    },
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
    let scenarios = match &cli.command {
        None => Scenario::embedded(),
        Some(Command::Run { scenarios }) => {
            let files = collect_files(scenarios)?;
            if files.is_empty() {
                return Err(Error::Usage(
                    "no scenario files found (give .toml files or folders holding them)".into(),
                ));
            }
            files
                .iter()
                .map(|f| Scenario::from_file(f))
                .collect::<Result<Vec<_>>>()?
        }
    };
    let mut names = std::collections::HashSet::new();
    for s in &scenarios {
        if !names.insert(&s.spec.name) {
            return Err(Error::Usage(format!(
                "two scenarios share the name '{}' and would write the same folder; rename one",
                s.spec.name
            )));
        }
    }
    run_and_report(&scenarios, &cli.common)
}

fn run_and_report(scenarios: &[Scenario], common: &Common) -> Result<ExitCode> {
    let opts = BatchOptions {
        progress: !common.quiet,
        plots: common.no_plots.then_some(false),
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
    println!(
        "results: {}/<scenario>/ (scenario.toml, trajectory.csv, metrics.json, *.png); table: {}",
        common.out.display(),
        common.out.join("summary.md").display()
    );
    Ok(if failed {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}
