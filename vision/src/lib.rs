//! `skytrack-vision`: the camera model, target detection and flat-Earth geolocation.
//!
//! Pure math, no I/O, nothing of Rapier or wgpu:
//!
//! - [`camera`]: the one definition of the gimbal attitude (`world_from_camera` from 3-2-1
//!   Euler angles) and of the pinhole projection, shared with the renderer;
//! - [`associate`]: nearest-neighbour association of candidate detections to the target, gated
//!   by a constant-velocity Kalman prediction's covariance;
//! - [`detect`]: the target in a frame — from the exact id image, or from the colour image alone
//!   by colour segmentation and connected components — as pixel count, sub-pixel centroid and
//!   bounding box;
//! - [`geolocate`]: centroid → line of sight in ENU → ground point by the flat-Earth
//!   approximation (2.7), with its first-order covariance under pixel and attitude noise.

pub mod associate;
pub mod camera;
pub mod detect;
pub mod geolocate;
