//! Image sequences: the world as render instances, camera views from the gimbal, and a writer
//! thread that encodes PNGs (fast compression) and writes them atomically while the loop renders
//! on.

use std::path::PathBuf;
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::thread::JoinHandle;

use glam::{DMat3, DVec3, Vec3};
use nalgebra::Vector3;
use skytrack_render::{BoxInstance, CameraView, Frame, Surface};
use skytrack_sim::scene::Scene;
use skytrack_sim::world::{VEHICLE_SIZE_M, World};
use skytrack_vision::camera::{GimbalAngles, Intrinsics};

use crate::output::write_atomic;

/// Id of the ground in id images; 0 is "nothing" (sky).
pub const GROUND_ID: u32 = 1;
/// Id of target i is `TARGET_ID_BASE + i`.
pub const TARGET_ID_BASE: u32 = 2;
/// Id of building b is `BUILDING_ID_BASE + b`.
pub const BUILDING_ID_BASE: u32 = 1000;

/// Which images a run saves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum FrameKinds {
    /// Colour frames only.
    Colour,
    /// Colour frames and 16-bit id images.
    Ids,
}

/// The ground and the buildings of a scene, for `Renderer::set_static`.
pub fn static_boxes(scene: &Scene, world: &World) -> Vec<BoxInstance> {
    let [gx, gy] = scene.ground_size_m;
    let mut out = vec![BoxInstance {
        centre: Vec3::new(0.0, 0.0, -0.5),
        half_extents: Vec3::new(gx as f32 / 2.0, gy as f32 / 2.0, 0.5),
        yaw_rad: 0.0,
        colour: [0.50, 0.55, 0.50],
        id: GROUND_ID,
        surface: Surface::Grid,
    }];
    for (i, b) in world.buildings().iter().enumerate() {
        out.push(BoxInstance {
            centre: Vec3::new(
                b.centre_m[0] as f32,
                b.centre_m[1] as f32,
                b.height_m as f32 / 2.0,
            ),
            half_extents: Vec3::new(
                b.size_m[0] as f32 / 2.0,
                b.size_m[1] as f32 / 2.0,
                b.height_m as f32 / 2.0,
            ),
            yaw_rad: b.yaw_deg.to_radians() as f32,
            colour: [0.80, 0.76, 0.70],
            id: BUILDING_ID_BASE + i as u32,
            surface: Surface::Plain,
        });
    }
    out
}

/// The target vehicles where they are now.
pub fn vehicle_boxes(world: &World) -> Vec<BoxInstance> {
    let [l, w, h] = VEHICLE_SIZE_M;
    (0..world.target_count())
        .filter_map(|i| {
            let c = world.target_centre(i)?;
            Some(BoxInstance {
                centre: Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32),
                half_extents: Vec3::new(l as f32 / 2.0, w as f32 / 2.0, h as f32 / 2.0),
                yaw_rad: world.target_yaw_rad(i)? as f32,
                colour: [0.92, 0.12, 0.10],
                id: TARGET_ID_BASE + i as u32,
                surface: Surface::Plain,
            })
        })
        .collect()
}

/// The render camera of a UAV: its position, the gimbal's `world_from_camera`, its intrinsics.
pub fn camera_view(
    position: &Vector3<f64>,
    attitude: &GimbalAngles,
    intrinsics: &Intrinsics,
) -> CameraView {
    let r = attitude.world_from_camera();
    let m = r.matrix();
    let col = |j: usize| DVec3::new(m[(0, j)], m[(1, j)], m[(2, j)]);
    let c = intrinsics.centre();
    CameraView {
        position: DVec3::new(position[0], position[1], position[2]),
        world_from_camera: DMat3::from_cols(col(0), col(1), col(2)),
        focal_px: intrinsics.focal_px,
        centre_px: [c[0], c[1]],
    }
}

enum Job {
    Colour {
        path: PathBuf,
        frame: Frame,
    },
    Ids {
        path: PathBuf,
        width: u32,
        height: u32,
        ids: Vec<u16>,
    },
}

/// Encodes and writes frames on a background thread.
pub struct FrameWriter {
    jobs: Option<SyncSender<Job>>,
    worker: Option<JoinHandle<Result<usize, String>>>,
}

fn encode_png(
    width: u32,
    height: u32,
    bytes: &[u8],
    colour: image::ExtendedColorType,
) -> Result<Vec<u8>, String> {
    use image::ImageEncoder;
    use image::codecs::png::{CompressionType, FilterType, PngEncoder};
    let mut png = Vec::new();
    PngEncoder::new_with_quality(&mut png, CompressionType::Fast, FilterType::Adaptive)
        .write_image(bytes, width, height, colour)
        .map_err(|e| e.to_string())?;
    Ok(png)
}

fn work(jobs: Receiver<Job>) -> Result<usize, String> {
    let mut written = 0;
    for job in jobs {
        let (path, png) = match job {
            Job::Colour { path, frame } => {
                let png = encode_png(
                    frame.width,
                    frame.height,
                    &frame.colour,
                    image::ExtendedColorType::Rgba8,
                )?;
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
                let png = encode_png(width, height, &bytes, image::ExtendedColorType::L16)?;
                (path, png)
            }
        };
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        }
        write_atomic(&path, &png).map_err(|e| format!("{}: {e}", path.display()))?;
        written += 1;
    }
    Ok(written)
}

impl FrameWriter {
    /// A writer with a bounded queue (back-pressure instead of unbounded memory).
    pub fn new() -> Self {
        let (tx, rx) = sync_channel(16);
        Self {
            jobs: Some(tx),
            worker: Some(std::thread::spawn(move || work(rx))),
        }
    }

    fn send(&self, job: Job) -> Result<(), String> {
        self.jobs
            .as_ref()
            .ok_or("writer already finished")?
            .send(job)
            .map_err(|_| "the PNG writer stopped (an earlier write failed)".to_string())
    }

    /// Queues a colour frame.
    pub fn colour(&self, path: PathBuf, frame: Frame) -> Result<(), String> {
        self.send(Job::Colour { path, frame })
    }

    /// Queues an id image as 16-bit grey (ids above 65535 saturate).
    pub fn ids(&self, path: PathBuf, frame: &Frame) -> Result<(), String> {
        let ids = frame
            .ids
            .iter()
            .map(|v| u16::try_from(*v).unwrap_or(u16::MAX))
            .collect();
        self.send(Job::Ids {
            path,
            width: frame.width,
            height: frame.height,
            ids,
        })
    }

    /// Waits for every queued frame; returns how many files were written.
    pub fn finish(mut self) -> Result<usize, String> {
        self.jobs = None;
        match self.worker.take() {
            Some(w) => w
                .join()
                .map_err(|_| "the PNG writer panicked".to_string())?,
            None => Ok(0),
        }
    }
}

impl Default for FrameWriter {
    fn default() -> Self {
        Self::new()
    }
}
