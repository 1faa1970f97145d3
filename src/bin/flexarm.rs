//! `flexarm`: run the paper's experiments and any scenario file on the SRV02 rotary flexible
//! joint. With no arguments it runs the embedded default scenarios (the paper's scenarios I and
//! II) into `results/`.

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;

use clap::{Args, Parser, Subcommand, ValueEnum};

use flexarm::app::{on_plants, run_batch, Animate, BatchOptions};
use flexarm::compare::{self, CompareOptions, CompareSet};
use flexarm::report::{summary_table, write_atomic};
use flexarm::scenario::{collect_files, ArmCache, PlantKind, ResolveOptions, Scenario};
use flexarm::validate::{self, ValidateOptions};
use flexarm::{Error, Result};

#[path = "flexarm/commands.rs"]
mod commands;
use commands::*;

#[derive(Parser)]
#[command(
    name = "flexarm",
    version,
    about = "Benchmark suite for flexible-joint robot control: the Quanser SRV02 rotary flexible joint under the paper's barrier ISMC + SMD",
    long_about = "Benchmark suite for flexible-joint robot control.\n\n\
With no subcommand, runs the paper's two experiments (scenario I: smoothed sine; scenario II: \
prefiltered square; both with TL = 0.35 sin(0.63 t) and the paper's gains) from the scenarios \
embedded in the binary on both plants (the analytic 4-state model, continuous coupling as in the \
paper; the rapier multibody, sampled at the same 10 µs period), writes every result under \
results/, and prints a summary table with one row per (scenario, plant). The two runs on the \
analytic plant (the files' own) also write arm.gif, the arm moving (see `flexarm animate --help`).\n\n\
Outputs per run, under <out>/<scenario name>/ (or <out>/<scenario name>-<plant>/ for a plant other \
than the file's own): scenario.toml (resolved, every default filled in), trajectory.csv (SI units: \
s, rad, rad/s, V), metrics.json (angles in degrees), PNG plots, and with --animate arm.gif; a run with the stiff integrator \
(timing.integrator = \"stiff\") also writes steps.csv, its accepted steps (docs/OUTPUTS.md).\n\n\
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
    /// Folder for the results (created if missing). For `arm`: the file to write (without it,
    /// standard output).
    #[arg(long, short, global = true, default_value = "results")]
    out: PathBuf,
    /// Do not write PNG plots (faster; CSV and JSON are still written); run, compare, sweep,
    /// validate.
    #[arg(long, global = true)]
    no_plots: bool,
    /// No progress bars.
    #[arg(long, short, global = true)]
    quiet: bool,
    /// Worker threads for parallel runs (default: one per core); run, compare, sweep, validate.
    #[arg(long, short = 'j', global = true)]
    jobs: Option<usize>,
    /// The most integration steps one run may take, for every scenario of run, compare and
    /// sweep (replaces each file's timing.max_steps, default 2e8: 100 times the paper's 20 s
    /// at 1e-5 s). A run above it is refused before it starts, with its count in the message.
    #[arg(long, global = true, value_name = "STEPS")]
    max_steps: Option<f64>,
    /// Refuse a URDF whose <collision> geometry disagrees with a link's <inertial> (mass, COM
    /// or inertia off by more than 5 %) instead of warning (exit code 2); for run, compare and
    /// sweep.
    #[arg(long, global = true)]
    strict: bool,
}

#[derive(Subcommand)]
enum Command {
    /// Run scenario files (TOML; a folder runs every *.toml in it).
    #[command(
        long_about = "Run scenario files (TOML). A folder runs every *.toml in it, sorted by name. \
All files are parsed and checked before any run starts: a bad file stops with exit code 2 and an \
error naming the file, the field and what is allowed. Runs go in parallel; each writes \
<out>/<name>/{scenario.toml, trajectory.csv, metrics.json, *.png} (and arm.gif with --animate). See scenarios/README.md for every field."
    )]
    Run {
        /// Scenario files or folders.
        #[arg(required = true)]
        scenarios: Vec<PathBuf>,
        /// Also write arm.gif in each run's folder: the arm moving, drawn from its URDF
        /// (`flexarm animate --help` says what a frame shows; about 2 s for a 20 s run).
        #[arg(long)]
        animate: bool,
        /// Run on this plant instead of the one each file names (`both`: on the analytic and
        /// the rapier plant). A run on the file's own plant writes <out>/<name>/, one on
        /// another plant <out>/<name>-<plant>/. Continuous coupling exists only for the
        /// analytic plant: on rapier such a scenario runs sampled at its own period, or at
        /// 1e-5 s for a stiff-integrator file, whose period is only its recording grid (noted
        /// in its resolved scenario.toml).
        #[arg(long, value_enum)]
        plant: Option<PlantChoice>,
    },
    /// Cross-validate the rapier plant against the analytic model (open-loop sweep + closed loop).
    #[command(
        long_about = "Cross-validate the rapier multibody plant against the analytic 4-state model.\n\n\
Open loop: scenarios/openloop_sine.toml (Vm = 1 + 3 sin(2π·0.5 t) V, 5 s) and openloop_sine_tl.toml \
(the same with TL = 0.35 sin(0.63 t)), embedded in the binary, on both plants with the same \
voltage held every h, for each physics step h of --steps; the analytic plant integrates the same \
held input with RK4 at ≤ 1e-4 s. Closed loop: the paper's paper_sine and paper_square (barrier \
ISMC + SMD), sampled coupling at their 1e-5 s control period on both plants, rapier at each \
physics step of --closed-steps, over a horizon of --closed-duration seconds. Chains: the rapier \
chain against the analytic chain (articulated-body algorithm) on scenarios/nlink/openloop_2dsfl.toml \
(N = 2, current drive) and openloop_chain4_vertical.toml (N = 4, gravity), the same inputs held every \
h of --chain-steps, over --chain-duration seconds.\n\n\
Reports per case max|Δy|, max|Δα|, max|Δθ| (deg), max|ΔVm| (V, closed loop), the observed order \
of convergence and the wall-clock cost per simulated second of each plant. Writes \
<out>/validate/report.md (the Markdown table with units, steps, orders and costs, also printed \
on stdout), <out>/validate/validate.csv and <out>/validate/convergence.png (log-log). The \
default settings take about 30 s on a 2-core machine (runs are sequential, so the costs \
are single-thread)."
    )]
    Validate {
        /// Physics steps of the open-loop sweep, s, comma-separated; each must divide 1 ms.
        #[arg(long, value_delimiter = ',', default_values_t = vec![1e-3, 5e-4, 1e-4, 5e-5, 1e-5])]
        steps: Vec<f64>,
        /// rapier physics steps of the closed-loop cases, s, comma-separated; each must divide
        /// the 1e-5 s control period.
        #[arg(long, value_delimiter = ',', default_values_t = vec![1e-5, 5e-6])]
        closed_steps: Vec<f64>,
        /// Horizon of the closed-loop cases, s (the paper's files run 20 s; 6 s covers the
        /// sine's onset and the square's first switch at 5 s and keeps the default run short).
        #[arg(long, default_value_t = 6.0)]
        closed_duration: f64,
        /// Skip the closed-loop cases.
        #[arg(long)]
        no_closed_loop: bool,
        /// Physics steps (= hold intervals) of the chain cases, s, comma-separated; each must
        /// divide 1 ms.
        #[arg(long, value_delimiter = ',', default_values_t = vec![1e-3, 1e-4, 1e-5])]
        chain_steps: Vec<f64>,
        /// Horizon of the chain cases, s (the scenario files run 5 s).
        #[arg(long, default_value_t = 2.0)]
        chain_duration: f64,
        /// Skip the chain cases.
        #[arg(long)]
        no_chains: bool,
        /// Also compare the rapier variants (spring, damping, input sampling, substeps) on the
        /// open-loop cases at 1e-3, 1e-4, 1e-5 s and write <out>/validate/variants.csv (adds
        /// about 75 s).
        #[arg(long)]
        variants: bool,
    },
    /// Run every controller on every scenario and write a comparison report.
    #[command(
        long_about = "Run every controller of a comparison set on every scenario, in parallel, and write <out>/compare/report.md (what was compared, on what, how tuned; per scenario a metrics table, a ranking and the check of the paper's claim; what won), the tables as CSV, one overlay PNG per scenario and plant (e1, α, Vm; whole run and zoomed after the transient) and each run's resolved scenario and metrics under <out>/compare/runs/.

Default: the embedded set scenarios/compare/compare_paper.toml — the barrier ISMC, LQR, pole placement, PID, classical ISMC (sign and boundary layer) and super-twisting ISMC on the paper's sine and square, nominal and ±20 % stiffness, with the disturbance (42 runs of 20 s at the paper's 1e-5 s; about a minute on 2 cores). Scenario files given on the command line replace the set's scenarios (their own [controller] is ignored); --set names another set file, and so does a set file given alone (`flexarm compare scenarios/compare/compare_nlink.toml`: the N-stage laws on the 2DSFL and a 4-stage chain).

Every run keeps its scenario's period: the comparison is at one timing for all controllers. --duration shortens every run.

Exit codes: 0 the comparison ran (a controller that diverges is a result, reported in the tables); 1 I/O failure; 2 bad input."
    )]
    Compare {
        /// Scenario files or folders (default: the set's scenarios), or one set file.
        scenarios: Vec<PathBuf>,
        /// A comparison set file: `scenarios = [...]` and `[[controllers]]` tables (default: the embedded
        /// scenarios/compare/compare_paper.toml).
        #[arg(long)]
        set: Option<PathBuf>,
        /// Plant(s) to run on: analytic (default), rapier (sampled at the scenarios' period,
        /// ~0.6 s per simulated second per run) or both.
        #[arg(long, value_enum, default_value_t = PlantChoice::Analytic)]
        plant: PlantChoice,
        /// Simulated time of every run, s (overrides the scenarios' timing.duration_s; the period is kept).
        #[arg(long)]
        duration: Option<f64>,
        /// Also write arm.gif (the arm moving, `flexarm animate --help`) in every run's folder
        /// under <out>/compare/runs/ (about 2 s per 20 s run).
        #[arg(long)]
        animate: bool,
    },
    /// Draw a finished run's arm moving into <RUN_FOLDER>/arm.gif.
    #[command(
        long_about = "Draw a finished run's arm moving: reads <RUN_FOLDER>/scenario.toml (the resolved scenario: URDF, stages, payload, tilt, end stops) and <RUN_FOLDER>/trajectory.csv, and writes <RUN_FOLDER>/arm.gif (the same file `flexarm run --animate` writes).

A frame shows the arm in the plane it turns in (from above for a horizontal arm such as the SRV02, from the side for a chain whose plane holds gravity): each hub and link as its URDF collision shapes, each link also as a blue segment to the next joint or the tip, with a thin line where it would be without deflection; the tip (orange dot); for a run with a reference the tip's reference position (grey: every link at its reference angle, no deflection); end stops and the payload where the scenario has them; the clock; and under the arm the tracking error e1 = y - xd (deg) growing as the run goes.

A deflection whose peak is below 5 degrees is drawn magnified so that it reads (the factor k, the largest of 1, 2, 5, 10, 20, 50, ... with k times the peak at most 20 degrees, is printed on the frame: \"α × 50\"); --magnify sets it.

Timing: 25 frames per second, each showing the recorded sample nearest its time; at most 30 s of animation: a longer run plays faster, and the frame says by how much (\"plays 3.3× real time\"). The paper's 20 s runs give 501 frames of 560 × 440 pixels.

Exit codes: 0 written; 1 I/O failure; 2 bad input (not a run folder, a bad scenario.toml or trajectory.csv)."
    )]
    Animate {
        /// Run folders (each holding scenario.toml and trajectory.csv).
        #[arg(required = true, value_name = "RUN_FOLDER")]
        folders: Vec<PathBuf>,
        /// Draw the deflections α magnified by this factor (> 0; default: chosen from the
        /// run's peak, 1 from 5° on).
        #[arg(long)]
        magnify: Option<f64>,
        /// Instead of the GIF, write the one frame nearest this time (s) as
        /// <RUN_FOLDER>/arm_<SECONDS>s.png (full colour; for a paper or a README).
        #[arg(long, value_name = "SECONDS")]
        frame: Option<f64>,
    },
    /// Write the URDF of an N-stage flexible-joint arm from a preset or an arm spec (TOML).
    #[command(
        long_about = "Write the URDF of an N-stage serial flexible-joint arm (stage j: motor joint θj → hub j → coaxial flex joint αj → link j, spring Kj across αj) from a built-in preset or from an arm spec file (TOML, one [[stage]] table per stage, SI units; every field, unit and default: urdf/README.md).

The file is written to --out FILE (atomically); without --out (left at the global option's default, `results`) it goes to standard output. It is valid URDF for other tools: standard elements for the bodies, joints, damping and gear ratios, the rest in the flexarm: namespace. flexarm loads it with `plant.urdf = \"FILE\"` in a scenario.

Presets: srv02 (the paper's SRV02, N = 1, the numbers of urdf/srv02_rotflex.urdf); quanser_2dsfl (Quanser's 2-DOF serial flexible link, N = 2, current drives); chain (--stages N identical SRV02 stages, --plane horizontal: axes vertical, no gravity torque; --plane vertical: axes horizontal, the chain hangs straight down at q = 0).

--print-spec writes the preset's (or the file's) spec as commented TOML instead: a starting point for your own arm.

Examples:
  flexarm arm --preset quanser_2dsfl --out urdf/quanser_2dsfl.urdf
  flexarm arm --preset chain --stages 8 --plane vertical --out chain8.urdf
  flexarm arm --preset srv02 --print-spec --out my_arm.toml
  flexarm arm my_arm.toml --out my_arm.urdf

Exit codes: 0 written; 1 I/O failure; 2 bad input (spec file or arguments)."
    )]
    Arm {
        /// An arm spec file (TOML); give this or --preset.
        #[arg(required_unless_present = "preset", conflicts_with = "preset")]
        spec: Option<PathBuf>,
        /// A built-in arm.
        #[arg(long, value_enum)]
        preset: Option<PresetChoice>,
        /// Number of stages of --preset chain (default 4).
        #[arg(long)]
        stages: Option<usize>,
        /// Plane of --preset chain (default horizontal).
        #[arg(long, value_enum)]
        plane: Option<PlaneChoice>,
        /// Write the spec (TOML) instead of the URDF.
        #[arg(long)]
        print_spec: bool,
    },
    /// Rank a controller on a published benchmark suite, beside the suite's baselines.
    #[command(
        long_about = "Run a controller on every task, plant and seed of a benchmark suite and rank it beside the suite's baselines: writes <out>/leaderboard-<suite>/leaderboard.md (the ranking, then per task and plant: the episode return, rms e1, max |e1| after 0.5 s, residual α, the input's total variation, failures, barrier escapes, time over the task's deflection limit) and leaderboard.csv (one row per controller, every number in full precision), and prints the ranking.

Suites (scenarios/suites/; a published suite never changes, a change is a new version): paper-v1 (the paper's sine and square at 1 kHz, both plants), rig-v1 (the 1 kHz rig: encoders, noise, DAC, delay; 4 seeds), nlink-v1 (the 2DSFL and the vertical 4-stage chain, both plants), robustness-v1 (stiffness ±20 %, disturbance and friction drawn; 8 seeds). The tasks are the Gymnasium tasks of the Python package (docs/TASKS.md): each run is the task's scenario file with the controller in place of its [controller], so `flexarm run` reproduces any cell.

The baselines' rows come from the suite's committed reference file (scenarios/suites/<suite>.reference.csv); --recompute-baselines runs them instead, and --baselines-only writes only them (the rows a reference file holds). A Python controller is ranked with flexarm.evaluate.

Examples:
  flexarm evaluate --suite paper-v1 --controller pole_placement --label my_poles
  flexarm evaluate --suite nlink-v1 --controller-file my_law.toml

Exit codes: 0 ranked (a controller that diverges is a result: its failures count); 1 I/O failure; 2 bad input."
    )]
    Evaluate {
        /// A published suite (paper-v1, rig-v1, nlink-v1, robustness-v1) or a suite file.
        #[arg(long, default_value = "paper-v1")]
        suite: String,
        /// A built-in law by its kind (lqr, pole_placement, pid, motor_pd, decoupled_lqr,
        /// barrier_ismc, …), with its default gains.
        #[arg(long, conflicts_with = "controller_file")]
        controller: Option<String>,
        /// A TOML file holding a [controller] table (a scenario's syntax, scenarios/README.md).
        #[arg(long, value_name = "FILE")]
        controller_file: Option<PathBuf>,
        /// The controller's label in the tables (default: its kind, or the file's stem).
        #[arg(long)]
        label: Option<String>,
        /// Run the baselines too instead of reading their rows from the suite's reference file.
        #[arg(long)]
        recompute_baselines: bool,
        /// Run only the baselines (the rows of the suite's reference file).
        #[arg(long, conflicts_with_all = ["controller", "controller_file"])]
        baselines_only: bool,
    },
    /// Linear analysis of a scenario's closed loop: eigenvalues, locus, the mode that goes unstable.
    #[command(
        long_about = "Linearize a scenario's closed loop (its plant, its law with the law's internal states: surface integrators, the sliding mode differentiator, filters) and write its eigenvalues, in two forms:
  continuous: the ODE of the continuous loop, dw/dt = F(w) with w = (plant state x, law states z); stable when every eigenvalue has Re < 0 (s^-1);
  sampled: the sampled loop's one-period map w_k -> w_k+1 at timing.period_s (input held over the period, the plant's own integrator, the law's states by timing.controller_integrator with the sample held); stable when every eigenvalue is inside the unit circle.
The scenario's coupling decides which form gives the verdict; both are written.

Point: at rest (x = 0, reference 0; the law's states from its start), or with --along N at N frozen points along the reference (t = i*duration/N: each stage on its reference with no deflection, the reference held). --vary FIELD=FROM..TO[:STEPS] repeats the analysis at rest for STEPS values (default 11) of a scenario field (a path as in sweep files: plant.stiffness_scale, timing.period_s, controller.gains.lambda2, ...) and reports where the loop crosses the stability boundary and which mode crosses.

Method: central differences of the code's own plant and law (relative step 1e-7; docs/ANALYSIS.md gives the error). Left out, and said so in analysis.md: saturation (the unsaturated law; a point at the limit is flagged), a barrier law's clamp (linearized inside its band |s| < eps), sensors and actuator models, the disturbance (an additive input). A rapier scenario is linearized on the analytic model of the same true arm. A digital law (a user's step function) cannot be linearized.

Writes <out>/<name>/ (default results/analyze/<name>/ when --out is left at its default):
  eigenvalues.csv  one row per eigenvalue, form and point: value, modulus, continuous-time rate (ln(mu)/T for the map), frequency (Hz), damping ratio, stable, and the states it lives in (participation factors >= 0.1; states y, ydot, theta, thetadot per stage, then the law's: z1, z2, eta, vo for the ISMC laws);
  locus.png        the eigenvalues at each point coloured from the first value to the last, the imaginary axis and the unit circle drawn;
  analysis.md      stable or not, the margin, the least stable mode at each point, the first crossing and its mode, every eigenvalue at the first point, what the linear model assumes;
  bands.md         with --bands DELTA (a barrier law): the bands eps1, eps2 and gains lambda1, lambda2 that hold a +-DELTA stiffness error by the rule of docs/NLINK.md section 3 (each loop's slope lambda/eps kept, lambda >= the worst perturbation D along the reference, computed on the nominal model), per stage and as one [controller.gains] table.

Examples:
  flexarm analyze scenarios/paper_sine.toml
  flexarm analyze scenarios/paper_sine.toml --vary controller.gains.lambda2=0.01..1:12
  flexarm analyze scenarios/nlink/track_sine_2dsfl.toml --vary plant.stiffness_scale=0.7..1.3:13
  flexarm analyze lqr_sine --along 5
  flexarm analyze scenarios/nlink/track_sine_chain4_vertical.toml --bands 0.2

Exit codes: 0 written (an unstable loop is a result); 1 I/O failure; 2 bad input (scenario, field, range)."
    )]
    Analyze {
        /// A scenario file (TOML), or a built-in scenario's name (paper_sine, nlink/track_sine_2dsfl, ...).
        scenario: String,
        /// Vary a field at rest: FIELD=FROM..TO[:STEPS] (STEPS values, default 11).
        #[arg(long, value_name = "FIELD=FROM..TO[:STEPS]")]
        vary: Option<String>,
        /// Linearize at N frozen points along the reference instead of at rest.
        #[arg(long, value_name = "N", conflicts_with = "vary")]
        along: Option<usize>,
        /// Also size the barrier law's bands for a ±DELTA stiffness error (0.2 for ±20 %) by
        /// the rule of docs/NLINK.md §3, from the nominal model along the reference: bands.md.
        #[arg(long, value_name = "DELTA")]
        bands: Option<f64>,
    },
    /// Parameter sweeps and Monte Carlo studies of one scenario (a sweep file, TOML).
    #[command(
        long_about = "Run a sweep file: one base scenario, [[axis]] tables that vary fields of its TOML (grid values, ranges, seeded random draws), every case in parallel (--jobs). The sweep file is checked before any case runs: every axis value is resolved on the base scenario, and so are the corners; a bad file stops with exit code 2 and an error naming the file, the axis and the fix, before anything is written. The total work (controller ticks over all cases) must stay under --max-total-ticks.

Writes <out>/<name>/: sweep.toml (the sweep as resolved), base.toml (the base scenario with [set]), results.csv (one row per case: case, the axis values, plant, controller, status, message, every metric of metrics.json; byte-identical whatever the thread count), summary.md and plots (heatmap, lines, histograms). --keep-trajectories also writes each case's run under runs/case_<k>/.

--shard K/N runs only the cases k with k mod N = K into <out>/<name>.shard-K-of-N/ (with shard.json); `flexarm sweep merge DIR...` checks that the folders are the N shards of one sweep and writes <out>/<name>/ as one unsharded run would (results.csv byte-identical). File format, examples, a Slurm job array and GNU parallel: docs/SWEEPS.md.

A run writes into <out>/.<name>.partial/ (a shard: .<name>.shard-K-of-N.partial/), one row per finished case in case order, and renames it at the end. A killed run leaves that folder: the same command with --resume continues from the rows it wrote (results.csv byte-identical to an uninterrupted run), and refuses if the sweep file, base scenario, options or binary changed. A run without --resume that finds it stops (exit 2) and says how to resume or remove it.

Exit codes: 0 the sweep ran (a case that diverges or fails is a row with its status); 1 I/O failure; 2 bad input."
    )]
    Sweep(SweepArgs),
}

/// `flexarm sweep FILE` or `flexarm sweep merge DIR...`.
#[derive(Args)]
#[command(subcommand_negates_reqs = true)]
struct SweepArgs {
    #[command(subcommand)]
    merge: Option<SweepCommand>,
    /// The sweep file (TOML; docs/SWEEPS.md).
    #[arg(required = true)]
    file: Option<PathBuf>,
    /// Run only the cases k with k mod N = K (0 ≤ K < N), into <out>/<name>.shard-K-of-N/.
    #[arg(long, value_name = "K/N")]
    shard: Option<String>,
    /// Also write each case's scenario.toml, trajectory.csv and metrics.json under runs/case_<k>/.
    #[arg(long)]
    keep_trajectories: bool,
    /// Refuse a sweep (or shard) above this many controller ticks in all (default 1e11).
    #[arg(long, value_name = "TICKS")]
    max_total_ticks: Option<f64>,
    /// Continue the interrupted run of this sweep (or shard) left in <out>/.<name>.partial/
    /// (.<name>.shard-K-of-N.partial/) from the rows it wrote; starts afresh if there is none.
    /// Refused if the sweep file, base scenario, options or binary differ from that run's.
    #[arg(long)]
    resume: bool,
}

#[derive(Subcommand)]
enum SweepCommand {
    /// Merge the shard folders of one sweep into <out>/<name>/ (results.csv as one unsharded run).
    Merge {
        /// The shard folders (<out>/<name>.shard-K-of-N/), all N of them.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
    },
}

/// The `--preset` of `flexarm arm`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum PresetChoice {
    /// The paper's SRV02 rotary flexible joint (N = 1).
    Srv02,
    /// Quanser's 2-DOF serial flexible link (N = 2).
    #[value(name = "quanser_2dsfl")]
    Quanser2dsfl,
    /// --stages identical SRV02 stages in --plane.
    Chain,
}

/// The `--plane` of `flexarm arm --preset chain`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum PlaneChoice {
    /// Joint axes +z (vertical), gravity along them.
    Horizontal,
    /// Joint axes +y (horizontal), the chain hangs down at q = 0.
    Vertical,
}

/// The `--plant` choice.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum PlantChoice {
    /// The paper's 4-state model (RK4).
    Analytic,
    /// The multibody from the URDF in rapier3d-f64.
    Rapier,
    /// Both, one run each.
    Both,
}

impl PlantChoice {
    fn kinds(self) -> &'static [PlantKind] {
        match self {
            PlantChoice::Analytic => &[PlantKind::Analytic],
            PlantChoice::Rapier => &[PlantKind::Rapier],
            PlantChoice::Both => &[PlantKind::Analytic, PlantKind::Rapier],
        }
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
    // The group every scenario of this command is resolved in: `--strict` and `--max-steps`
    // are its options, and a URDF that several scenarios name is parsed once.
    let arms = Arc::new(ArmCache::new(ResolveOptions {
        urdf: flexarm::model::urdf::UrdfOptions {
            strict_geometry: cli.common.strict,
        },
        max_steps: cli.common.max_steps,
    })?);
    if matches!(
        cli.command,
        Some(Command::Arm { .. } | Command::Validate { .. } | Command::Animate { .. })
    ) && (cli.common.strict || cli.common.max_steps.is_some())
    {
        return Err(Error::Usage(
            "--strict and --max-steps apply to run, compare and sweep; `arm` writes files, `validate` runs its fixed cases as they are defined and `animate` draws finished runs".into(),
        ));
    }
    if let Some(j) = cli.common.jobs {
        if j == 0 {
            return Err(Error::Usage(
                "--jobs 0: give the number of worker threads, at least 1 (default: one per core)"
                    .into(),
            ));
        }
        rayon::ThreadPoolBuilder::new()
            .num_threads(j)
            .build_global()
            .map_err(|e| Error::Usage(format!("--jobs {j}: {e}")))?;
    }
    if let Some(Command::Arm {
        spec,
        preset,
        stages,
        plane,
        print_spec,
    }) = &cli.command
    {
        return run_arm(
            spec.as_deref(),
            *preset,
            *stages,
            *plane,
            *print_spec,
            &cli.common,
        );
    }
    if let Some(Command::Compare {
        scenarios,
        set,
        plant,
        duration,
        animate,
    }) = &cli.command
    {
        return run_compare(
            scenarios,
            set.as_deref(),
            *plant,
            *duration,
            *animate,
            &arms,
            &cli.common,
        );
    }
    if let Some(Command::Animate {
        folders,
        magnify,
        frame,
    }) = &cli.command
    {
        return run_animate(folders, *magnify, *frame);
    }
    if let Some(Command::Analyze {
        scenario,
        vary,
        along,
        bands,
    }) = &cli.command
    {
        return run_analyze(
            scenario,
            vary.as_deref(),
            *along,
            *bands,
            &arms,
            &cli.common,
        );
    }
    if let Some(Command::Sweep(args)) = &cli.command {
        return run_sweep(args, &arms, &cli.common);
    }
    if let Some(Command::Evaluate {
        suite,
        controller,
        controller_file,
        label,
        recompute_baselines,
        baselines_only,
    }) = &cli.command
    {
        return run_evaluate(
            suite,
            controller.as_deref(),
            controller_file.as_deref(),
            label.as_deref(),
            *recompute_baselines || *baselines_only,
            *baselines_only,
            &cli.common,
        );
    }
    let (scenarios, animate) = match &cli.command {
        None => (
            on_plants(
                Scenario::embedded_in(&arms)?,
                Some(PlantChoice::Both.kinds()),
            )?,
            Animate::FilePlant,
        ),
        Some(Command::Run {
            scenarios,
            plant,
            animate,
        }) => {
            let files = collect_files(scenarios)?;
            if files.is_empty() {
                return Err(Error::Usage(
                    "no scenario files found (give .toml files or folders holding them)".into(),
                ));
            }
            let parsed = files
                .iter()
                .map(|f| Scenario::from_file_in(f, &arms))
                .collect::<Result<Vec<_>>>()?;
            (
                on_plants(parsed, plant.map(PlantChoice::kinds))?,
                if *animate { Animate::All } else { Animate::No },
            )
        }
        Some(Command::Validate {
            steps,
            closed_steps,
            closed_duration,
            no_closed_loop,
            chain_steps,
            chain_duration,
            no_chains,
            variants,
        }) => {
            let opts = ValidateOptions {
                open_loop_steps: steps.clone(),
                closed_loop_steps: closed_steps.clone(),
                closed_loop_duration: *closed_duration,
                closed_loop: !no_closed_loop,
                chain_steps: chain_steps.clone(),
                chain_duration: *chain_duration,
                chains: !no_chains,
                variants: *variants,
                progress: !cli.common.quiet,
                plots: !cli.common.no_plots,
            };
            return run_validate(&opts, &cli.common);
        }
        Some(
            Command::Compare { .. }
            | Command::Arm { .. }
            | Command::Sweep(_)
            | Command::Evaluate { .. }
            | Command::Analyze { .. }
            | Command::Animate { .. },
        ) => {
            unreachable!("dispatched above")
        }
    };
    run_and_report(&scenarios, animate, &cli.common)
}
