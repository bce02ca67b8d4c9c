//! `skytrack-vision`: camera model, target detection and flat-Earth geolocation.
//!
//! Pure math, no I/O: pixel <-> ray in the camera frame, the gimbal's 3-2-1 Euler rotation
//! `world_from_camera`, the target's centroid in an id or colour frame, and geolocation (2.7) with
//! its first-order covariance. The code arrives with the issue "Vision in the loop"; until then the
//! crate is present so the workspace layout of DESIGN.md §1 holds.
