//! A recording whose logger died before finishing it (SIGKILL, a crash) is repaired when the
//! run ends, so that every MCAP reader opens it: the file is copied up to its last complete
//! chunk into a finished one beside it, which then replaces it (`stance_record::recover`).
//! The run summary says the recording ended early, when and why.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufReader, BufWriter, Seek, SeekFrom};
use std::path::{Path, PathBuf};

use std::process::ExitCode;

use serde::Serialize;
use stance_record::{WriterOptions, is_finished, recover};

/// Arguments of `stance repair`.
#[derive(Debug, clap::Args)]
pub struct RepairArgs {
    /// The MCAP file to repair in place (a copy is written beside it and renamed over it).
    file: PathBuf,
}

/// `stance repair`: 0 repaired or already finished, 1 not a recording or the repair failed.
pub fn main(args: &RepairArgs) -> ExitCode {
    let path = &args.file;
    if let Err(e) = crate::plot::read_recording(path) {
        eprintln!("stance repair: {e:#}");
        return ExitCode::from(1);
    }
    match repair_if_unfinished(path, "repaired by stance repair", None) {
        None => {
            println!("{}: finished already, nothing to repair", path.display());
            ExitCode::SUCCESS
        }
        Some(EndedEarly { error: Some(e), .. }) => {
            eprintln!("stance repair: {}: {e}", path.display());
            ExitCode::from(1)
        }
        Some(e) => {
            println!(
                "{}: repaired: {} messages up to its last complete chunk",
                path.display(),
                e.messages_kept
            );
            ExitCode::SUCCESS
        }
    }
}

/// How a recording ended early.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EndedEarly {
    /// Why: how the logger ended ("killed by SIGKILL", …).
    pub cause: String,
    /// Where the recording now ends: its last message, in seconds from the run's start;
    /// absent if nothing was kept.
    pub at_s: Option<f64>,
    /// Messages kept.
    pub messages_kept: u64,
    /// Whether the file was repaired (finished with summary and footer); if not, `error`
    /// says why and only a linear reader (`stance report`) gets through it.
    pub repaired: bool,
    /// Why the repair failed, if it did.
    pub error: Option<String>,
}

/// Repairs `path` if its writer did not finish it; `None` if the file is finished or was
/// never written. `run_start_ns` is the run's start (CLOCK_MONOTONIC ns) when known,
/// `cause` how the logger ended.
pub fn repair_if_unfinished(
    path: &Path,
    cause: &str,
    run_start_ns: Option<u64>,
) -> Option<EndedEarly> {
    let mut file = File::open(path).ok()?;
    let failed = |error: String| EndedEarly {
        cause: cause.to_owned(),
        at_s: None,
        messages_kept: 0,
        repaired: false,
        error: Some(error),
    };
    match is_finished(&mut file) {
        Ok(true) => return None,
        Ok(false) => {}
        Err(e) => return Some(failed(format!("reading {}: {e}", path.display()))),
    }
    let tmp = beside(path, ".recovering");
    let mut note = BTreeMap::from([("cause".to_owned(), cause.to_owned())]);
    if let Some(t0) = run_start_ns {
        note.insert("run_start_ns".to_owned(), t0.to_string());
    }
    let result = file
        .seek(SeekFrom::Start(0))
        .map_err(|e| format!("reading {}: {e}", path.display()))
        .and_then(|_| File::create(&tmp).map_err(|e| format!("creating {}: {e}", tmp.display())))
        .and_then(|out| {
            recover(
                BufReader::new(file),
                BufWriter::new(out),
                WriterOptions::default(),
                &note,
            )
            .map_err(|e| e.to_string())
        })
        .and_then(|kept| {
            std::fs::rename(&tmp, path)
                .map(|()| kept)
                .map_err(|e| format!("renaming {} to {}: {e}", tmp.display(), path.display()))
        });
    match result {
        Ok(kept) => Some(EndedEarly {
            cause: cause.to_owned(),
            at_s: kept
                .last_log_time
                .zip(run_start_ns)
                .map(|(t, t0)| t.saturating_sub(t0) as f64 * 1e-9),
            messages_kept: kept.messages,
            repaired: true,
            error: None,
        }),
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            Some(failed(e))
        }
    }
}

fn beside(path: &Path, suffix: &str) -> PathBuf {
    let mut name = path.as_os_str().to_owned();
    name.push(suffix);
    PathBuf::from(name)
}
