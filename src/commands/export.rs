//! `marc export`: a training checkpoint → a controller bundle; `marc inspect`: a bundle → a
//! report (header, contents, the controller's verdict).

use std::path::{Path, PathBuf};

/// Arguments of `marc export`.
#[derive(Debug, clap::Args)]
pub struct ExportArgs {
    /// Training checkpoint (JSON, written by the trainer).
    #[arg(long)]
    pub checkpoint: PathBuf,
    /// Bundle file to write (only once the controller's own checks accept it).
    #[arg(long)]
    pub out: PathBuf,
}

/// Arguments of `marc inspect`.
#[derive(Debug, clap::Args)]
pub struct InspectArgs {
    /// Bundle file to read.
    pub bundle: PathBuf,
}

fn located(path: &Path, e: impl std::fmt::Display) -> String {
    format!("{}: {e}", path.display())
}

/// Exports a checkpoint and prints what was written.
pub fn export(args: &ExportArgs) -> Result<(), String> {
    let checkpoint = marc_export::read_checkpoint(&args.checkpoint).map_err(|e| e.to_string())?;
    let bytes = marc_export::export(&checkpoint).map_err(|e| located(&args.checkpoint, e))?;
    // `export` has had the bundle accepted by the controller already: this only reads it back
    // for the summary.
    let inspection = marc_export::inspect(&bytes).map_err(|e| located(&args.out, e))?;
    std::fs::write(&args.out, &bytes).map_err(|e| located(&args.out, e))?;
    let c = &inspection.contents;
    let agents: Vec<&str> = c.agents.iter().map(|a| a.role.name()).collect();
    println!("wrote {} bytes to {}", bytes.len(), args.out.display());
    println!("  task {} (agents: {})", c.task, agents.join(", "));
    println!(
        "  from {}: {} environment steps, {} updates, seed {}",
        args.checkpoint.display(),
        checkpoint.env_steps,
        checkpoint.updates,
        checkpoint.seed
    );
    println!(
        "  control period {} s, decimation {}; payload CRC-32 {:#010x}",
        c.control_period_s,
        c.decimation,
        inspection.header.crc_stored.unwrap_or_default()
    );
    Ok(())
}

/// Prints the report of a bundle; a refused bundle prints what could be read and fails.
pub fn inspect(args: &InspectArgs) -> Result<(), String> {
    let bytes = std::fs::read(&args.bundle).map_err(|e| located(&args.bundle, e))?;
    match marc_export::inspect(&bytes) {
        Ok(inspection) => {
            println!("{inspection}");
            Ok(())
        }
        Err(e) => {
            println!("{}", e.report());
            Err(located(&args.bundle, e))
        }
    }
}
