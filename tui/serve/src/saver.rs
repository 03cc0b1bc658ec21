//! One writer thread for every recording the server saves, so concurrent sessions never race.
//!
//! `Store::save` picks the next sequence number by listing the room, so two sessions saving at
//! once could pick the same name; here every save goes through one queue, in order. On shutdown the
//! queue is drained before the thread ends, so no finished run is lost.

use std::path::PathBuf;
use std::sync::Mutex;
use std::sync::mpsc;
use std::thread::JoinHandle;

use sds_core::dynamics::DT;
use sds_core::recording::Recording;

use sds_run::store::Store;

/// The outcome of one save: the file written, or why not.
pub type Saved = Result<PathBuf, String>;

struct Job {
    room: String,
    recording: Recording,
    reply: mpsc::Sender<Saved>,
}

/// The saving thread's handle.
pub struct Saver {
    tx: Mutex<Option<mpsc::Sender<Job>>>,
    thread: Mutex<Option<JoinHandle<()>>>,
}

impl Saver {
    /// Starts the thread that writes into `store`.
    pub fn start(store: Store) -> std::io::Result<Self> {
        let (tx, rx) = mpsc::channel::<Job>();
        let thread = std::thread::Builder::new().name("sds-saver".into()).spawn(move || {
            for job in rx {
                let result = store.save(&job.room, &job.recording).map_err(|e| e.to_string());
                match &result {
                    Ok(path) => eprintln!("saved {}", path.display()),
                    Err(e) => eprintln!("error: could not save a run in room {}: {e}", job.room),
                }
                job.reply.send(result).ok();
            }
        })?;
        Ok(Self { tx: Mutex::new(Some(tx)), thread: Mutex::new(Some(thread)) })
    }

    /// Queues a save; the receiver gets the result once it is on disk.
    pub fn submit(&self, room: &str, recording: Recording) -> mpsc::Receiver<Saved> {
        let (reply, rx) = mpsc::channel();
        let job = Job { room: room.to_string(), recording, reply };
        let sent = self.tx.lock().ok().and_then(|tx| tx.as_ref().map(|tx| tx.send(job).is_ok()));
        if sent != Some(true) {
            // Only after `finish`: say so rather than lose the run silently.
            eprintln!("error: a run in room {room} arrived after shutdown and was not saved");
        }
        rx
    }

    /// Saves and waits for the result.
    pub fn save(&self, room: &str, recording: Recording) -> Saved {
        self.submit(room, recording).recv().unwrap_or_else(|_| Err("the server is shutting down".into()))
    }

    /// Writes everything queued, then stops the thread.
    pub fn finish(&self) {
        if let Ok(mut tx) = self.tx.lock() {
            tx.take();
        }
        if let Some(t) = self.thread.lock().ok().and_then(|mut t| t.take()) {
            t.join().ok();
        }
    }
}

/// The text the end screen shows for a save.
pub fn saved_message(room: &str, saved: &Saved) -> String {
    match saved {
        Ok(path) => format!(
            "saved: you are now a ghost in room {room} ({})",
            path.file_name().map(|n| n.to_string_lossy()).unwrap_or_default()
        ),
        Err(e) => format!("could not save your run: {e}"),
    }
}

/// Seconds of game time a recording covers.
pub fn run_seconds(rec: &Recording) -> f64 {
    rec.frames.len().saturating_sub(1) as f64 * DT
}

/// The rule for a run whose player vanished (or idled out, or the server stopped) mid-game: it is
/// kept, with outcome timeout, only if it lasted at least `min_seconds`; shorter ones are dropped.
pub fn keep_unfinished(rec: &Recording, min_seconds: f64) -> bool {
    run_seconds(rec) >= min_seconds
}
