//! The flags several commands share, defined once and flattened into each command's arguments
//! (`#[command(flatten)]`), and the one way they become a [`Config`]:
//! [`Config::resolve`], a flag over the file over the default, in every command (and in the
//! Python package, which calls the same function). `--quiet` is the top-level `Cli`'s, global.

use std::path::PathBuf;

use clap::builder::{PossibleValuesParser, TypedValueParser};
use clap::Args;
use lidartrack::config::{Config, ConfigOverrides};
use lidartrack::track::AssociationMode;
use lidartrack::types::SensorModel;

/// `--config FILE`.
#[derive(Debug, Clone, Default, Args)]
pub(super) struct ConfigFlag {
    /// Configuration file (TOML; `lidartrack config --print-default` writes every field,
    /// documented); fields it leaves out take their defaults
    #[arg(long = "config", value_name = "FILE")]
    pub(super) path: Option<PathBuf>,
}

/// `--sensor MODEL`.
#[derive(Debug, Clone, Default, Args)]
pub(super) struct SensorFlag {
    /// Sensor model: hdl32e, vlp16, vlp32c, hdl64e (beam tables, ring inference, firing
    /// timing), or auto for any other spinning LiDAR (rings from the scan itself) [default:
    /// the configuration's `[sensor] model`, hdl32e]
    #[arg(long = "sensor", value_name = "MODEL")]
    pub(super) model: Option<SensorModel>,
}

/// `--mode MODE`.
#[derive(Debug, Clone, Default, Args)]
pub(super) struct ModeFlag {
    /// Association mode: conventional (plain GNN) or enhanced (the paper's: the geometric
    /// model decides ambiguous groups) [default: the configuration's `[tracking] association`,
    /// enhanced]
    #[arg(long = "mode", value_name = "MODE", value_parser = mode_parser())]
    pub(super) mode: Option<AssociationMode>,
}

/// The names `--help` lists, parsed by the library's `FromStr`.
fn mode_parser() -> impl TypedValueParser<Value = AssociationMode> {
    PossibleValuesParser::new(AssociationMode::NAMES).try_map(|s| s.parse::<AssociationMode>())
}

impl ConfigFlag {
    /// The file's configuration, or the paper's defaults without one.
    pub(super) fn load(&self) -> lidartrack::Result<Config> {
        self.resolve(Config::default, None, None)
    }

    /// `--config` over `default`, then `--sensor` and `--mode` (when the command has them)
    /// over both.
    pub(super) fn resolve(
        &self,
        default: impl FnOnce() -> Config,
        sensor: Option<&SensorFlag>,
        mode: Option<&ModeFlag>,
    ) -> lidartrack::Result<Config> {
        let overrides = ConfigOverrides {
            sensor: sensor.and_then(|s| s.model),
            association: mode.and_then(|m| m.mode),
        };
        Config::resolve(self.path.as_deref(), default, overrides)
    }
}

#[cfg(test)]
mod tests {
    use clap::Parser;

    use super::*;

    #[derive(Debug, Parser)]
    struct Cmd {
        #[command(flatten)]
        config: ConfigFlag,
        #[command(flatten)]
        sensor: SensorFlag,
        #[command(flatten)]
        mode: ModeFlag,
    }

    #[test]
    fn shared_flags_parse_with_the_library_names_and_resolve_over_the_default() {
        let c = Cmd::try_parse_from(["x", "--sensor", "hdl64e", "--mode", "conventional"]).unwrap();
        let cfg = c
            .config
            .resolve(Config::default, Some(&c.sensor), Some(&c.mode))
            .unwrap();
        assert_eq!(cfg.sensor.model, SensorModel::Hdl64e);
        assert_eq!(cfg.tracking.association, AssociationMode::Conventional);
        let c = Cmd::try_parse_from(["x"]).unwrap();
        assert_eq!(c.config.load().unwrap(), Config::default());
        let e = Cmd::try_parse_from(["x", "--mode", "greedy"])
            .unwrap_err()
            .to_string();
        assert!(e.contains("conventional") && e.contains("enhanced"), "{e}");
    }
}
