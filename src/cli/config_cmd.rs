//! `lidartrack config`: print the default configuration as documented TOML, or check a file.

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use lidartrack::config::Config;

#[derive(Debug, Args)]
#[command(
    after_help = "Examples:\n  lidartrack config --print-default > lidartrack.toml\n  \
                        lidartrack config --check lidartrack.toml"
)]
pub struct ConfigArgs {
    /// Print the default configuration, every field documented, as TOML.
    #[arg(long)]
    print_default: bool,
    /// Read a configuration file, report errors, and print it with defaults filled in.
    #[arg(long, value_name = "FILE", conflicts_with = "print_default")]
    check: Option<PathBuf>,
}

pub fn run(args: ConfigArgs) -> anyhow::Result<()> {
    let cfg = match &args.check {
        Some(path) => Config::from_file(path)?,
        None if args.print_default => Config::default(),
        None => {
            anyhow::bail!("give --print-default or --check FILE (see lidartrack config --help)")
        }
    };
    print!(
        "{}",
        cfg.to_documented_toml().context("printing configuration")?
    );
    Ok(())
}
