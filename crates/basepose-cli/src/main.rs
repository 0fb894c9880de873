//! `basepose`: the command line of basepose. Files, configs, output and progress live
//! here; every number comes from `basepose-core`.

mod config;
mod fail;
mod output;
mod pixels;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

use crate::fail::{Fail, FailExt};
use crate::output::Format;

/// Where the base of a mobile manipulator really is, from one image of a known target.
#[derive(Debug, Parser)]
#[command(name = "basepose", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Camera estimate (f, S, pose) from pixel coordinates of the target points.
    Solve {
        /// Config file (TOML, or JSON by extension): [camera], [target], [solver].
        #[arg(long)]
        config: PathBuf,
        /// Pixel coordinates, one `x,y` per target point in order (CSV or JSON).
        #[arg(long)]
        pixels: PathBuf,
        /// Output format.
        #[arg(long, value_enum, default_value = "human")]
        format: Format,
    },
}

fn run(cli: Cli) -> Result<(), Fail> {
    match cli.command {
        Command::Solve { config, pixels, format } => solve(&config, &pixels, format),
    }
}

fn solve(config: &std::path::Path, pixels: &std::path::Path, format: Format) -> Result<(), Fail> {
    let cfg = config::Config::load(config)?;
    let px = pixels::read_pixels(pixels)?;
    let sensor = cfg.sensor().usage(format!("config {}: [camera]", config.display()))?;
    let points = cfg.points();
    if px.len() != points.len() {
        return Err(Fail::usage(format!(
            "pixels {} has {} points but target.points in {} has {}",
            pixels.display(),
            px.len(),
            config.display(),
            points.len()
        )));
    }
    let est = basepose_core::solve_lines(&points, &px, &sensor, &cfg.line_options()).processing(format!(
        "solving {} with {}",
        pixels.display(),
        config.display()
    ))?;
    let units = cfg.target.units.name();
    match format {
        Format::Json => println!("{}", output::estimate_json(&est, units)),
        Format::Human => print!("{}", output::estimate_table(&est, units)),
    }
    Ok(())
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            // clap prints help/version to stdout (exit 0) and usage errors to stderr (exit 2).
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            eprintln!("basepose: error: {f}");
            ExitCode::from(u8::try_from(f.code).unwrap_or(1))
        }
    }
}
