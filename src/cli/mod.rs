//! Command implementations (the CLI edge: files, figures, terminal output).

#[cfg(feature = "bag")]
pub mod analyze;
#[cfg(feature = "bag")]
pub mod bag;
pub mod bearings;
#[cfg(feature = "dataset")]
pub mod dataset;
pub mod modes;
pub mod record;
#[cfg(feature = "ros")]
pub mod replay;
#[cfg(feature = "ros")]
pub mod run;
pub mod simulate;
pub mod sweep;
pub mod tvms;

use std::path::PathBuf;

use clap::Args;
use gearbox_sim::config::{ParamLayers, Params};
use gearbox_sim::error::ConfigError;

/// A command failure: bad input (exit 2) or a failure while running (exit 1).
#[derive(Debug)]
pub enum CliError {
    Input(String),
    Run(String),
    /// Stopped by a signal after finishing its output (exit status 128 + signal).
    Interrupted {
        signal: i32,
        message: String,
    },
}

impl CliError {
    pub fn message(&self) -> &str {
        match self {
            CliError::Input(m) | CliError::Run(m) => m,
            CliError::Interrupted { message, .. } => message,
        }
    }

    pub fn exit_code(&self) -> u8 {
        match self {
            CliError::Input(_) => 2,
            CliError::Run(_) => 1,
            CliError::Interrupted { signal, .. } => (128 + signal).clamp(1, 255) as u8,
        }
    }
}

impl From<ConfigError> for CliError {
    fn from(e: ConfigError) -> Self {
        CliError::Input(e.to_string())
    }
}

/// Parameter sources shared by every command.
#[derive(Debug, Clone, Args)]
pub struct ParamArgs {
    /// A ROS 2 parameter file (`gearbox_sim: ros__parameters: …`) layered over params/default.yaml
    /// (repeatable: later files over earlier ones, as `ros2 run --params-file`).
    #[arg(long, value_name = "FILE")]
    pub params_file: Vec<PathBuf>,
    /// Override one parameter, e.g. `--set speed_rpm=3000` (repeatable; units in the names).
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<String>,
}

impl ParamArgs {
    /// The defaults with the params file layered over them (no `--set` yet).
    pub fn layers_without_overrides(&self) -> Result<ParamLayers, CliError> {
        let mut layers = ParamLayers::defaults();
        self.apply_files(&mut layers)?;
        Ok(layers)
    }

    /// Layers the params files, in order, over `layers`.
    fn apply_files(&self, layers: &mut ParamLayers) -> Result<(), CliError> {
        for path in &self.params_file {
            let name = path.display().to_string();
            let text = std::fs::read_to_string(path).map_err(|e| {
                CliError::Input(format!("{name}: cannot read the params file: {e}"))
            })?;
            layers.apply_file(&name, &text)?;
        }
        Ok(())
    }

    /// The defaults, then `base` (a params-file text `(name, text)`, e.g. a bag's own
    /// parameters), then the params file and the overrides.
    pub fn layers_over(&self, base: Option<(&str, &str)>) -> Result<ParamLayers, CliError> {
        let mut layers = ParamLayers::defaults();
        if let Some((name, text)) = base {
            layers.apply_file(name, text)?;
        }
        self.apply_files(&mut layers)?;
        for s in &self.set {
            layers.apply_override(s)?;
        }
        Ok(layers)
    }

    /// The layered, not yet validated parameters.
    pub fn layers(&self) -> Result<ParamLayers, CliError> {
        let mut layers = self.layers_without_overrides()?;
        for s in &self.set {
            layers.apply_override(s)?;
        }
        Ok(layers)
    }

    /// Validated SI parameters.
    pub fn params(&self) -> Result<Params, CliError> {
        Ok(self.layers()?.validate()?)
    }
}

/// `gearbox-sim params`: the effective parameter set, validated, as a params file.
pub fn print_params(args: &ParamArgs) -> Result<(), CliError> {
    let layers = args.layers()?;
    layers.validate()?;
    print!("{}", gearbox_sim::description::params_file_text(&layers));
    Ok(())
}

/// Creates the directory a file goes into, naming it in the error.
pub fn create_parent_dir(path: &std::path::Path) -> Result<(), CliError> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| {
            CliError::Run(format!(
                "{}: cannot create the directory: {e}",
                dir.display()
            ))
        })?;
    }
    Ok(())
}

/// Writes a file, naming it in the error.
pub fn write_file(path: &std::path::Path, bytes: &[u8]) -> Result<(), CliError> {
    create_parent_dir(path)?;
    std::fs::write(path, bytes)
        .map_err(|e| CliError::Run(format!("{}: cannot write: {e}", path.display())))
}
