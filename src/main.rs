//! The `apsis` command-line tool: parse, run, map the outcome to an exit code.

use clap::Parser;

fn main() {
    let cli = apsis::cli::Cli::parse();
    let code = match apsis::cli::run(cli) {
        Ok(apsis::commands::Outcome::Success) => 0,
        Ok(apsis::commands::Outcome::GoalNotMet) => 1,
        Err(e) => {
            eprintln!("error: {e}");
            apsis::cli::exit_code_for(&e)
        }
    };
    std::process::exit(code);
}
