//! Image sequences on disk: `frames/uav{j}/{n:06}.png` (colour) and, with ids,
//! `frames/uav{j}/ids/{n:06}.png` (16-bit grey), with depth `frames/uav{j}/depth/{n:06}.tiff`
//! (32-bit float metres along the optical axis, uncompressed TIFF), with the sequence's camera metadata and
//! ground-truth labels in `frames/uav{j}/coco.json` ([`super::coco`]) and, in the MOTChallenge
//! format, `frames/uav{j}/gt/gt.txt` with `seqinfo.ini` ([`super::mot`]) — rewritten every
//! [`COCO_EVERY`] frames and at the end, so a run that fails keeps the labels of all but its
//! last few frames. A writer thread encodes the PNGs (fast compression) and writes them
//! atomically while the loop renders on; the first write that fails stops the writer, and the
//! run learns why at its next frame.

use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::thread::JoinHandle;

use skytrack_render::Frame;

use std::collections::BTreeMap;

use super::coco::CocoSequence;
use super::error::OutputError;
use super::files::{encode_float_tiff, encode_png, write_atomic};
use crate::run::{FrameKinds, FrameMeta, FrameSink, SinkError};

enum Job {
    Colour {
        path: PathBuf,
        width: u32,
        height: u32,
        rgba: Vec<u8>,
    },
    Ids {
        path: PathBuf,
        width: u32,
        height: u32,
        ids: Vec<u16>,
    },
    Depth {
        path: PathBuf,
        width: u32,
        height: u32,
        depth_m: Vec<f32>,
    },
}

/// The writer thread stopped: why.
#[derive(Debug, thiserror::Error)]
pub enum FrameWriteError {
    /// A frame could not be written.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// The writer thread panicked.
    #[error("the PNG writer thread panicked")]
    Panicked,
    /// The writer is gone without saying why (it was finished already).
    #[error("the PNG writer has stopped")]
    Stopped,
}

/// Encodes and writes frames on a background thread; implements [`FrameSink`].
pub struct FrameWriter {
    dir: PathBuf,
    jobs: Mutex<Option<SyncSender<Job>>>,
    worker: Mutex<Option<JoinHandle<Result<usize, OutputError>>>>,
    /// Each UAV's labels so far.
    labels: Mutex<BTreeMap<usize, CocoSequence>>,
}

/// `coco.json` is rewritten after every this many frames of a UAV.
pub const COCO_EVERY: usize = 25;

fn work(jobs: Receiver<Job>) -> Result<usize, OutputError> {
    let mut written = 0;
    for job in jobs {
        let (path, png) = match job {
            Job::Colour {
                path,
                width,
                height,
                rgba,
            } => {
                let png = encode_png(&path, width, height, &rgba, image::ExtendedColorType::Rgba8)?;
                (path, png)
            }
            Job::Ids {
                path,
                width,
                height,
                ids,
            } => {
                // The encoder takes 16-bit samples in native byte order (PNG stores big-endian).
                let bytes: Vec<u8> = ids.iter().flat_map(|v| v.to_ne_bytes()).collect();
                let png = encode_png(&path, width, height, &bytes, image::ExtendedColorType::L16)?;
                (path, png)
            }
            Job::Depth {
                path,
                width,
                height,
                depth_m,
            } => {
                let tiff = encode_float_tiff(width, height, &depth_m);
                (path, tiff)
            }
        };
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(|source| OutputError::Io {
                path: dir.to_path_buf(),
                source,
            })?;
        }
        write_atomic(&path, &png)?;
        written += 1;
    }
    Ok(written)
}

impl FrameWriter {
    /// A writer into `dir` (the run's `frames/` folder) with a bounded queue (back-pressure
    /// instead of unbounded memory).
    pub fn new(dir: &Path) -> Self {
        let (tx, rx) = sync_channel(16);
        Self {
            dir: dir.to_path_buf(),
            jobs: Mutex::new(Some(tx)),
            worker: Mutex::new(Some(std::thread::spawn(move || work(rx)))),
            labels: Mutex::new(BTreeMap::new()),
        }
    }

    /// Writes UAV `uav`'s `coco.json`, `gt/gt.txt` and `seqinfo.ini` from its labels so far.
    fn write_labels(&self, uav: usize, labels: &CocoSequence) -> Result<(), OutputError> {
        let dir = self.dir.join(format!("uav{uav}"));
        std::fs::create_dir_all(&dir).map_err(|source| OutputError::Io {
            path: dir.clone(),
            source,
        })?;
        let path = dir.join("coco.json");
        let text =
            serde_json::to_string(&labels.to_json()).map_err(|source| OutputError::Json {
                path: path.clone(),
                source,
            })?;
        write_atomic(&path, text.as_bytes())?;
        let gt = dir.join("gt");
        std::fs::create_dir_all(&gt).map_err(|source| OutputError::Io {
            path: gt.clone(),
            source,
        })?;
        write_atomic(&gt.join("gt.txt"), labels.mot().gt_txt().as_bytes())?;
        let info = labels.mot().seqinfo(&format!("uav{uav}"));
        write_atomic(&dir.join("seqinfo.ini"), info.as_bytes())
    }

    /// Waits for the writer thread and returns how many files it wrote, or why it stopped.
    fn join(&self) -> Result<usize, FrameWriteError> {
        if let Ok(mut jobs) = self.jobs.lock() {
            *jobs = None;
        }
        let worker = self.worker.lock().ok().and_then(|mut w| w.take());
        match worker {
            Some(w) => match w.join() {
                Ok(result) => Ok(result?),
                Err(_) => Err(FrameWriteError::Panicked),
            },
            None => Err(FrameWriteError::Stopped),
        }
    }

    fn send(&self, job: Job) -> Result<(), FrameWriteError> {
        let sent = match self.jobs.lock() {
            Ok(jobs) => jobs.as_ref().is_some_and(|tx| tx.send(job).is_ok()),
            Err(_) => false,
        };
        if sent {
            return Ok(());
        }
        // The writer stopped: its result says why.
        self.join().and(Err(FrameWriteError::Stopped))
    }

    /// Waits for every queued frame and writes the labels; returns how many image files were
    /// written.
    pub fn finish(&self) -> Result<usize, FrameWriteError> {
        let written = self.join()?;
        let labels =
            std::mem::take(&mut *self.labels.lock().map_err(|_| FrameWriteError::Panicked)?);
        for (uav, seq) in &labels {
            self.write_labels(*uav, seq)?;
        }
        Ok(written)
    }
}

impl FrameSink for FrameWriter {
    fn frame(
        &self,
        uav: usize,
        index: usize,
        frame: &Frame,
        kinds: FrameKinds,
        meta: &FrameMeta,
    ) -> Result<(), SinkError> {
        let dir = self.dir.join(format!("uav{uav}"));
        {
            let mut labels = self.labels.lock().map_err(|_| FrameWriteError::Panicked)?;
            let seq = labels.entry(uav).or_default();
            seq.add(&format!("{index:06}.png"), frame, meta);
            if seq.len().is_multiple_of(COCO_EVERY) {
                self.write_labels(uav, seq).map_err(FrameWriteError::from)?;
            }
        }
        if kinds.depth() {
            self.send(Job::Depth {
                path: dir.join("depth").join(format!("{index:06}.tiff")),
                width: frame.width,
                height: frame.height,
                depth_m: frame.depth_m.clone(),
            })?;
        }
        if kinds.ids() {
            // Ids above 65535 saturate; the scene's ids stay far below.
            let ids = frame
                .ids
                .iter()
                .map(|v| u16::try_from(*v).unwrap_or(u16::MAX))
                .collect();
            self.send(Job::Ids {
                path: dir.join("ids").join(format!("{index:06}.png")),
                width: frame.width,
                height: frame.height,
                ids,
            })?;
        }
        // Only the colour goes to the writer: the ids and depth were queued above, in their
        // own encodings.
        self.send(Job::Colour {
            path: dir.join(format!("{index:06}.png")),
            width: frame.width,
            height: frame.height,
            rgba: frame.colour.clone(),
        })?;
        Ok(())
    }
}
