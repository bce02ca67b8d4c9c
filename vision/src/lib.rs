//! `skytrack-vision`: the camera model and, to come, target detection and flat-Earth
//! geolocation.
//!
//! Pure math, no I/O. [`camera`] holds the one definition of the gimbal attitude
//! (`world_from_camera` from 3-2-1 Euler angles) and of the pinhole projection, shared by the
//! simulator's frustum test and, later, by the renderer and the geolocation (2.7).
#![warn(missing_docs)]

pub mod camera;
