//! The `rcsa` command-line tool: validate, plan, run and verify machine descriptions, print the
//! JSON Schema, write a starter machine. The only crate that prints or draws; the numbers all
//! come from the library crates.
//!
//! Exit codes: 0 success, 1 runtime failure (including a failed verification), 2 bad input
//! (unreadable or invalid files, bad arguments).

mod check;
mod commands;
mod inspect;
mod interrupt;
mod npy;
mod plots;
mod report;
mod run;
mod verify;
mod write;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Position-dependent machine-tool dynamics by receptance coupling (RCSA).
#[derive(Debug, Parser)]
#[command(name = "rcsa", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Check a machine description and summarise it (exit 2 with every problem if invalid).
    Validate(check::ValidateArgs),
    /// Print the coupling stages and what each depends on.
    Plan(check::PlanArgs),
    /// Run the sweep: CSV per output, run.json, plots (SVG and PNG) and report.md.
    Run(run::RunArgs),
    /// Check FBS at chosen positions against (a) the modal-coordinate assembly of the same modes
    /// (must agree to round-off) and (b) direct assembly of the full-order FE models.
    Verify(verify::VerifyArgs),
    /// Print what a data file holds: each UFF dataset with its type and key values, or a
    /// modal-data JSON file's nodes and modes.
    Inspect(inspect::InspectArgs),
    /// Print the JSON Schema of machine descriptions.
    Schema,
    /// Write a commented starter machine (`machine.yaml`, runs as-is) and its JSON Schema.
    Init {
        /// Directory to write into (default: the current one).
        dir: Option<PathBuf>,
    },
}

/// Writes to stdout. A closed pipe (`rcsa run … | head`) ends the program quietly with success
/// instead of panicking as `println!` does; other write errors are reported once.
pub fn emit(text: &str) {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    if let Err(e) = out.write_all(text.as_bytes()).and_then(|_| out.flush()) {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            std::process::exit(0);
        }
        eprintln!("error: cannot write to standard output: {e}");
        std::process::exit(1);
    }
}

/// `println!` through [`emit`].
#[macro_export]
macro_rules! say {
    ($($t:tt)*) => {
        $crate::emit(&format!("{}\n", format_args!($($t)*)))
    };
}

/// An error of the user's input (exit code 2), as opposed to a runtime failure (exit code 1).
#[derive(Debug)]
pub struct BadInput(pub String);

impl std::fmt::Display for BadInput {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for BadInput {}

/// A verification that ran but failed its tolerance (exit code 1, message already printed).
#[derive(Debug)]
pub struct VerificationFailed;

impl std::fmt::Display for VerificationFailed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("verification failed")
    }
}

impl std::error::Error for VerificationFailed {}

fn main() -> ExitCode {
    let cli = Cli::parse();
    interrupt::install();
    if let Err(e) = rcsa_core::InstructionSet::requested() {
        eprintln!("error: {e}");
        return ExitCode::from(2);
    }
    let result = match cli.command {
        Command::Validate(args) => check::validate(&args),
        Command::Plan(args) => check::plan(&args),
        Command::Run(args) => run::run(&args),
        Command::Inspect(args) => inspect::inspect(&args),
        Command::Verify(args) => verify::verify(&args),
        Command::Schema => {
            emit(&rcsa_machine::json_schema());
            Ok(())
        }
        Command::Init { dir } => commands::init(dir.as_deref()),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            if e.downcast_ref::<interrupt::Interrupted>().is_some() {
                eprintln!("{e:#}");
                return ExitCode::from(interrupt::EXIT_CODE);
            }
            if e.downcast_ref::<VerificationFailed>().is_none() {
                eprintln!("error: {e:#}");
            }
            ExitCode::from(exit_code(&e))
        }
    }
}

/// 2 for bad input (the user's files or arguments), 1 for everything else.
fn exit_code(e: &anyhow::Error) -> u8 {
    use rcsa_machine::MachineError;
    for cause in e.chain() {
        if cause.downcast_ref::<BadInput>().is_some() {
            return 2;
        }
        if let Some(m) = cause.downcast_ref::<MachineError>() {
            return match m {
                MachineError::Parse { .. } | MachineError::Invalid(_) => 2,
                MachineError::Core(_) | MachineError::Fe(_) | MachineError::Stopped { .. } => 1,
            };
        }
    }
    1
}
