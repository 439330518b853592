//! `whitted`: the command-line front end.
//!
//! Exit codes: 0 on success, 1 on bad input (a one-line `error: …` on stderr), 2 on a
//! usage error (from clap).

mod args;
mod audit;
mod bench;
mod heatmaps;
mod info;
mod plot;
mod progress;
mod raysets;
mod render_cmd;
mod scene_input;
mod trace;

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    // A panic is a bug in whitted, never the user's fault: say so in one line.
    std::panic::set_hook(Box::new(|info| {
        let msg = info
            .payload()
            .downcast_ref::<&str>()
            .map(|s| (*s).to_owned())
            .or_else(|| info.payload().downcast_ref::<String>().cloned())
            .unwrap_or_default();
        let at = info.location().map(|l| format!(" at {}:{}", l.file(), l.line())).unwrap_or_default();
        eprintln!("error: internal error{at}: {msg} (this is a bug in whitted; please report it)");
    }));
    let cli = args::Cli::parse();
    whitted_formats::io::set_memory_limit(cli.memory_limit);
    let result = match cli.command {
        args::Command::Render(a) => render_cmd::run(&a),
        args::Command::Info(a) => info::run(&a),
        args::Command::Bench(a) => bench::run_bench(&a),
        args::Command::Trace(a) => trace::run(&a),
        args::Command::Audit(a) => audit::run(&a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", one_line(&e));
            ExitCode::from(1)
        }
    }
}

/// The error and its causes on one line.
fn one_line(e: &anyhow::Error) -> String {
    let mut s = format!("{e:#}");
    s.retain(|c| c != '\n' && c != '\r');
    s
}
