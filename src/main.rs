//! The `aro` command: argument parsing, and each command handed to its function in `cli`.
//! Everything else is the library.

mod cli;

use aro::driver::Settings;
use clap::{Parser, Subcommand, ValueEnum};
use cli::check::Emit;
use cli::output::{load, Output};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "aro",
    version,
    about = "Check and run aro models: robust explicit MPC and process flowsheets"
)]
struct Cli {
    /// Directory of the standard library (default: $ARO_STDLIB, else the `stdlib` folder of this
    /// installation).
    #[arg(long, global = true, value_name = "DIR")]
    stdlib: Option<PathBuf>,
    /// When to colour diagnostics.
    #[arg(long, global = true, value_enum, default_value_t = Color::Auto)]
    color: Color,
    /// How aro-MPC predicted states enter the program: `sparse` (state variables tied by the
    /// model equalities, as the thesis does) or `condensed` (states substituted out).
    #[arg(long, global = true, value_enum, default_value_t = FormulationArg::Sparse)]
    formulation: FormulationArg,
    /// Treat warnings as errors: a model with a warning does not check.
    #[arg(long, global = true)]
    deny_warnings: bool,
    /// Memory, in GiB, a robust counterpart may be estimated to need; a larger one is refused
    /// before it is built.
    #[arg(long, global = true, value_name = "GIB", default_value_t = 4.0)]
    memory_limit: f64,
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, ValueEnum)]
enum Color {
    Auto,
    Always,
    Never,
}

#[derive(Clone, Copy, ValueEnum)]
enum FormulationArg {
    Sparse,
    Condensed,
}

#[derive(Clone, Copy, ValueEnum)]
enum DualisationArg {
    /// Simplified sets: intersected boxes merged, implied rows dropped, l1 epigraphs for boxes.
    Compact,
    /// Every polyhedral set as `G xi <= h`, dualised by LP duality (thesis eq. 12).
    Polyhedral,
}

impl From<DualisationArg> for aro::robust::Dualisation {
    fn from(d: DualisationArg) -> Self {
        match d {
            DualisationArg::Compact => aro::robust::Dualisation::Compact,
            DualisationArg::Polyhedral => aro::robust::Dualisation::Polyhedral,
        }
    }
}

#[derive(Subcommand)]
enum Command {
    /// Parse and check model files: names, shapes, dimensions and units.
    Check {
        /// Model files (`.aro`).
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// Print the result as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Check a model and print its lowered form.
    Lower {
        file: PathBuf,
        /// What to print.
        #[arg(long, value_enum, default_value_t = Emit::Ir)]
        emit: Emit,
    },
    /// Solve every robust controller of a model and write its explicit control laws.
    Solve {
        file: PathBuf,
        /// How uncertainty sets are dualised.
        #[arg(long, value_enum, default_value_t = DualisationArg::Compact)]
        dualisation: DualisationArg,
        /// Folder for the laws (`<controller>.laws.json`); default: print a summary only.
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Print the laws as JSON on standard output.
        #[arg(long)]
        json: bool,
    },
    /// Solve every aro-MPC controller and write its explicit laws as dependency-free C99
    /// (`<model>.h`, `<model>.c`): tables and one step function per controller.
    Export {
        file: PathBuf,
        /// Folder for the header and the source (default: `out/<model name>`).
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Blocks of laws per controller, solved along its nominal closed loop.
        #[arg(long, default_value_t = 1, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=10_000))]
        blocks: usize,
    },
    /// Solve every robust controller, then check each robust constraint over its sets directly.
    Certify {
        file: PathBuf,
        #[arg(long, value_enum, default_value_t = DualisationArg::Compact)]
        dualisation: DualisationArg,
    },
    /// Time parsing, lowering and solving of a model's aro-MPC controllers against the control
    /// horizon (M = P), or of generated systems against their number of states.
    Bench {
        /// A model with an aro-MPC controller; omit with `--states`.
        file: Option<PathBuf>,
        /// Control horizons to time (M = P).
        #[arg(long, value_delimiter = ',', default_value = "10,20,30,40,50")]
        horizons: Vec<usize>,
        /// Instead of a file: generated systems with these numbers of states (and as many
        /// inputs and factors), at the first horizon given.
        #[arg(long, value_delimiter = ',')]
        states: Vec<usize>,
        /// Runs per point; the median is reported.
        #[arg(long, default_value_t = 3)]
        repeat: usize,
        /// The aro-MPC controller to time (default: the first one the file declares).
        #[arg(long, value_name = "NAME")]
        controller: Option<String>,
    },
    /// Run every `closed_loop` and `horizon_sweep` simulation of a model (linear and ODE
    /// plants) and report the thesis's Table 2 metrics for each controller and scenario.
    Simulate {
        file: PathBuf,
        /// Folder for `<simulation>.json`, `.md`, `.trajectories.json` and the SVG figures.
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Print the results as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Check a model, report everything it declares, and run its simulations, writing their
    /// tables and figures (into `out/<model name>` unless `--out` says otherwise).
    Run {
        file: PathBuf,
        /// Folder for the tables and figures.
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Print the report as JSON.
        #[arg(long)]
        json: bool,
        /// Run only these studies (default: every study).
        #[arg(long, value_name = "NAME", value_delimiter = ',')]
        study: Vec<String>,
        /// Run no study: only the simulations and flowsheets.
        #[arg(long)]
        no_studies: bool,
        /// Evaluate shard k of n of each sweep and Monte-Carlo study (every n-th chunk of
        /// samples), for `aro merge` to combine.
        #[arg(long, value_name = "K/N")]
        shard: Option<String>,
        /// Worker threads for studies (default: one per core).
        #[arg(long)]
        threads: Option<usize>,
    },
    /// Explain an error code (`aro explain E0601`): what it means, a model that produces
    /// it and how to fix it. Without a code, list every code.
    Explain { code: Option<String> },
    /// Combine the records files of the shards of a study (`aro run --shard k/n`) into its
    /// result, as one unsharded run would have written it.
    Merge {
        file: PathBuf,
        /// The study.
        #[arg(long)]
        study: String,
        /// The shards' records files (`<study>.shard-k-of-n.records.jsonl`).
        #[arg(required = true)]
        records: Vec<PathBuf>,
        /// Folder for the result (default: `out/<model>`).
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
    },
}

fn stdlib_dir(opt: Option<PathBuf>) -> PathBuf {
    if let Some(p) = opt.or_else(|| std::env::var_os("ARO_STDLIB").map(PathBuf::from)) {
        return p;
    }
    // An installed binary looks beside itself; a build in the source tree finds the tree's.
    if let Ok(exe) = std::env::current_exe() {
        for anc in exe.ancestors().skip(1).take(4) {
            let cand = anc.join("stdlib");
            if cand.join("mpc.aro").is_file() {
                return cand;
            }
        }
    }
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("stdlib")
}

/// Stack for the thread that parses and checks: the passes recurse over the syntax tree, whose
/// depth the parser bounds (`MAX_NESTING`, `MAX_CHAIN`) but which can still be deep.
const STACK_BYTES: usize = 256 << 20;

fn main() -> ExitCode {
    // A closed pipe (`aro solve model.aro | head -1`) ends the program as it ends any Unix
    // tool, rather than as a panic in `println!`.
    #[cfg(unix)]
    // SAFETY: restores the default action of SIGPIPE before any other thread exists; no
    // handler of the program's own is replaced.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = Cli::parse();
    match std::thread::Builder::new()
        .stack_size(STACK_BYTES)
        .spawn(move || run(cli))
    {
        Ok(h) => h.join().unwrap_or(ExitCode::from(101)),
        Err(e) => {
            eprintln!("error: cannot start the checker thread: {e}");
            ExitCode::from(101)
        }
    }
}

/// Runs the command: the global options made into the driver's settings and the printing
/// options, then the command's function in `cli`.
fn run(cli: Cli) -> ExitCode {
    let stdlib = stdlib_dir(cli.stdlib);
    let color = match cli.color {
        Color::Always => true,
        Color::Never => false,
        Color::Auto => std::io::stderr().is_terminal(),
    };
    let mut settings = Settings {
        formulation: match cli.formulation {
            FormulationArg::Sparse => aro::control::aro_mpc::Formulation::Sparse,
            FormulationArg::Condensed => aro::control::aro_mpc::Formulation::Condensed,
        },
        memory_limit: cli.memory_limit * (1u64 << 30) as f64,
        ..Settings::default()
    };
    let out_for = |json: bool| Output {
        color,
        json,
        deny_warnings: cli.deny_warnings,
        memory_limit: settings.memory_limit,
    };
    let text = out_for(false);
    let exit = match cli.command {
        Command::Check { files, json } => cli::check::check_cmd(&files, &stdlib, &out_for(json)),
        Command::Explain { code } => cli::explain::explain_cmd(code.as_deref()),
        Command::Lower { file, emit } => {
            cli::check::lower_cmd(&file, emit, &stdlib, &settings, &text)
        }
        Command::Solve {
            file,
            dualisation,
            out,
            json,
        } => {
            settings.dualisation = dualisation.into();
            let o = out_for(json);
            match load(&file, &stdlib, &o) {
                Ok(c) => cli::solve::solve_cmd(&file, &c, &settings, out.as_deref(), &o, false),
                Err(code) => code,
            }
        }
        Command::Export { file, out, blocks } => {
            cli::solve::export_cmd(&file, out.as_deref(), blocks, &stdlib, &settings, &text)
        }
        Command::Certify { file, dualisation } => {
            settings.dualisation = dualisation.into();
            match load(&file, &stdlib, &text) {
                Ok(c) => cli::solve::solve_cmd(&file, &c, &settings, None, &text, true),
                Err(code) => code,
            }
        }
        Command::Bench {
            file,
            horizons,
            states,
            repeat,
            controller,
        } => cli::bench::bench_cmd(
            file.as_deref(),
            &horizons,
            &states,
            repeat.max(1),
            controller.as_deref(),
            &stdlib,
            &settings,
            &text,
        ),
        Command::Simulate { file, out, json } => {
            cli::simulate::simulate_cmd(&file, out.as_deref(), &stdlib, &out_for(json))
        }
        Command::Merge {
            file,
            study,
            records,
            out,
        } => {
            let args = cli::study::MergeArgs {
                file,
                study,
                records,
                out,
            };
            cli::study::merge_cmd(&args, &stdlib, &text)
        }
        Command::Run {
            file,
            out,
            json,
            study,
            no_studies,
            shard,
            threads,
        } => {
            let args = cli::run::RunArgs {
                file,
                out,
                study,
                no_studies,
                shard,
                threads,
            };
            cli::run::run_cmd(&args, &stdlib, &out_for(json))
        }
    };
    ExitCode::from(exit.code())
}
