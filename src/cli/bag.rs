//! `gearbox-sim bag …`: tools for rosbag2 bags.

use std::io::Write as _;
use std::path::PathBuf;

use clap::{Args, Subcommand};
use gearbox_sim::bag::{self, BagError, BagOptions, BagWriter, QosProfile};
use gearbox_sim::msgs::{AccelerationBlock, Header, Time};

use super::CliError;

#[derive(Debug, Clone, Subcommand)]
pub enum BagCommand {
    /// Rewrite an interrupted or damaged recording into a complete bag: every message of every
    /// intact chunk, with indexes, statistics and metadata.yaml; reports what was lost.
    Repair {
        /// The bag directory.
        dir: PathBuf,
    },
    /// Test helper: records numbered AccelerationBlock messages in a loop until killed (or
    /// `--messages`), printing `flushed N` each time N messages are safely on disk.
    #[command(hide = true)]
    RecordTestLoop(RecordTestLoopArgs),
}

#[derive(Debug, Clone, Args)]
pub struct RecordTestLoopArgs {
    /// The bag directory to create.
    pub dir: PathBuf,
    /// Stop after this many messages (default: never).
    #[arg(long)]
    pub messages: Option<u64>,
    /// Chunk size, bytes.
    #[arg(long, default_value_t = 8192)]
    pub chunk_size: u64,
    /// Split files at this size, bytes.
    #[arg(long)]
    pub max_file_size: Option<u64>,
}

fn bag_error(e: BagError) -> CliError {
    match e {
        BagError::NotABag { .. } | BagError::Exists { .. } | BagError::Options { .. } => {
            CliError::Input(e.to_string())
        }
        _ => CliError::Run(e.to_string()),
    }
}

pub fn run(cmd: &BagCommand) -> Result<(), CliError> {
    match cmd {
        BagCommand::Repair { dir } => {
            let s = bag::repair(dir).map_err(bag_error)?;
            println!(
                "{}: {} messages in {} file(s); {} file(s) were unfinished",
                dir.display(),
                s.message_count,
                s.files.len(),
                s.unfinished_files.len()
            );
            let lost = match s.messages_lost {
                Some(n) => n.to_string(),
                None => "an unknown number of".into(),
            };
            println!(
                "kept {} chunk(s); lost {} chunk(s), {lost} message(s), {} unreadable byte(s)",
                s.chunks_kept, s.chunks_lost, s.unreadable_bytes
            );
            for (a, b) in &s.lost_time_ranges {
                println!(
                    "lost log time {:.6} s … {:.6} s",
                    *a as f64 * 1e-9,
                    *b as f64 * 1e-9
                );
            }
            for f in &s.damaged_files {
                println!("damaged: {}", f.display());
            }
            Ok(())
        }
        BagCommand::RecordTestLoop(args) => record_test_loop(args),
    }
}

/// The `i`-th message of the test recording: the same formula is checked by tests/bag_repair.rs.
pub fn test_block(i: u64) -> AccelerationBlock {
    AccelerationBlock {
        header: Header {
            stamp: Time::from_nanos(i * 1_000_000),
            frame_id: "x".repeat((i % 5) as usize),
        },
        sensor_id: format!("s{i}"),
        sample_rate: 51_200.0,
        first_sample_index: i * 64,
        unit: "m/s^2".into(),
        sensitivity: 0.010_197,
        samples: (0..(i % 4) * 16).map(|k| (i * 64 + k) as f32).collect(),
    }
}

fn record_test_loop(args: &RecordTestLoopArgs) -> Result<(), CliError> {
    let options = BagOptions {
        chunk_size: args.chunk_size,
        max_file_size: args.max_file_size,
        ..BagOptions::default()
    };
    let mut w = BagWriter::create(&args.dir, options).map_err(bag_error)?;
    let id = w
        .add_topic::<AccelerationBlock>("/gearbox/accel", QosProfile::sensor_data())
        .map_err(bag_error)?;
    let mut out = std::io::stdout();
    let mut i = 0u64;
    while args.messages.is_none_or(|n| i < n) {
        let t = 1_000_000_000 + i * 1_000_000;
        w.write(id, t, t, &test_block(i)).map_err(bag_error)?;
        i += 1;
        if i.is_multiple_of(100) {
            w.flush().map_err(bag_error)?;
            let _ = writeln!(out, "flushed {i}");
            let _ = out.flush();
        }
    }
    let s = w.finish().map_err(bag_error)?;
    println!("finished {}", s.message_count);
    Ok(())
}
