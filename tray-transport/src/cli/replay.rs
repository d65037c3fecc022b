//! `tray-transport replay`: an animated GIF of a simulated run from its log.

use std::path::PathBuf;

use tray_transport::controller::TraySystem;
use tray_transport::object::Cuboid;
use tray_transport::report::{read_log, replay_gif, ReplayConfig};

use super::args::{count, positive};

/// Replay a run from its log.csv as an animated GIF (side and top view: the arm, the tray,
/// the object, its contact forces and the plan's last stage).
#[derive(clap::Args, Debug)]
pub struct ReplayArgs {
    /// The run's output directory (with log.csv), as `simulate --out` wrote it.
    #[arg(default_value = "out/rectangle")]
    pub run: PathBuf,
    /// The GIF to write (default <run>/replay.gif).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Log rows per frame (6 at 8 ms: 48 ms of motion a frame).
    #[arg(long, default_value_t = 6, value_parser = count)]
    pub rows_per_frame: usize,
    /// The plant's friction coefficient, for the contact forces of the logged Lambda.
    #[arg(long, default_value_t = 0.2, value_parser = positive)]
    pub mu: f64,
}

/// Runs the command.
pub fn replay(args: &ReplayArgs) -> Result<(), Box<dyn std::error::Error>> {
    let log = args.run.join("log.csv");
    let rows = read_log(&log)?;
    let system = TraySystem::iiwa14(Cuboid::paper())?;
    let name = args
        .run
        .file_name()
        .map_or("run".to_string(), |s| s.to_string_lossy().into_owned());
    let config = ReplayConfig {
        rows_per_frame: args.rows_per_frame,
        frame_delay_ms: (8 * args.rows_per_frame) as u32,
        ..ReplayConfig::new(name)
    };
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| args.run.join("replay.gif"));
    let file = replay_gif(&rows, &system, args.mu, &config, &out)?;
    println!(
        "{} frames of {} log rows written to {}",
        rows.len().div_ceil(args.rows_per_frame),
        rows.len(),
        file.display()
    );
    Ok(())
}
