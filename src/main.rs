//! The `hkt-track` binary: parse, set up logging, run, and turn errors into one line.

use clap::Parser;

fn main() -> std::process::ExitCode {
    let cli = hkt_track::cli::Cli::parse();
    hkt_track::logging::init_quiet(cli.verbose, cli.log_format, cli.narrates());
    match hkt_track::cli::run(cli) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            // One line: the error and its causes, outermost first.
            let chain: Vec<String> = e.chain().map(|c| c.to_string()).collect();
            eprintln!("hkt-track: error: {}", chain.join(": "));
            // 78 where a restart cannot help (bad config, a folder another build or
            // configuration started), so that systemd does not restart in a loop.
            std::process::ExitCode::from(hkt_track::cli::exit_status(&e))
        }
    }
}
