//! How the camera's picture looks: the realism options, all off by default (flat Lambert boxes
//! under a fixed light, a uniform sky colour, a noiseless ideal sensor).
//!
//! - `msaa_samples`: 4× multisampling of the colour image (the id image stays one exact sample
//!   per pixel centre, drawn in its own pass);
//! - `sun`: a directional sun with a shadow map (buildings and vehicles cast shadows);
//! - `sky`: a sky gradient by view direction, brightest round the sun;
//! - `textures`: buildings in a palette of facade colours chosen per building, with windows by
//!   floor and column and gravel roofs; an asphalt ground with patches (procedural, no images);
//! - `sensor`: exposure (a gain before the 8-bit clip), then shot noise (Poisson, as a Gaussian of
//!   variance signal/full-well) and read noise (Gaussian, in 8-bit digital numbers), drawn per
//!   pixel and channel from a counter-based hash of (seed, frame, camera, pixel), so a run
//!   is repeatable;
//! - lens distortion is per camera ([`crate::CameraView::distortion`]): the scene is rendered
//!   through the pinhole into a margin-padded image and resampled through the Brown–Conrady
//!   model (OpenCV's k1, k2, p1, p2), colour bilinearly, ids at the nearest pixel.

use glam::DVec3;

use crate::error::RenderError;

/// The realism options.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Look {
    /// Colour samples per pixel: 1 (off) or 4.
    pub msaa_samples: u32,
    /// A sun casting shadows (`None`: the fixed fill light, no shadows).
    pub sun: Option<Sun>,
    /// The sky gradient (off: a uniform sky colour).
    pub sky: bool,
    /// Varied building colours, facades, roofs and a road texture.
    pub textures: bool,
    /// Exposure and sensor noise (`None`: an ideal sensor).
    pub sensor: Option<Sensor>,
}

/// A directional sun with shadow mapping.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sun {
    /// Azimuth of the sun, clockwise from north (deg).
    pub azimuth_cw_from_north_deg: f64,
    /// Elevation above the horizon (deg), in (0, 90].
    pub elevation_deg: f64,
    /// Side of the square shadow map (px), 256…8192.
    pub shadow_map_px: u32,
}

impl Default for Sun {
    /// A mid-morning sun in the south-east.
    fn default() -> Self {
        Self {
            azimuth_cw_from_north_deg: 135.0,
            elevation_deg: 50.0,
            shadow_map_px: 1024,
        }
    }
}

impl Sun {
    /// Unit vector towards the sun in ENU.
    pub fn direction(&self) -> DVec3 {
        let (az, el) = (
            self.azimuth_cw_from_north_deg.to_radians(),
            self.elevation_deg.to_radians(),
        );
        DVec3::new(az.sin() * el.cos(), az.cos() * el.cos(), el.sin())
    }
}

/// Exposure and noise of the image sensor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sensor {
    /// Gain on the scene's linear intensity before the 8-bit clip (1: as rendered).
    pub exposure: f64,
    /// Read noise, standard deviation in 8-bit digital numbers (0: none).
    pub read_noise_dn: f64,
    /// Full-well capacity in electrons at a full-scale pixel; shot noise has standard deviation
    /// √(s·N)/N of full scale at signal s (0: no shot noise).
    pub full_well_e: f64,
    /// Seed of the noise stream.
    pub seed: u64,
}

impl Default for Sensor {
    /// A small sensor in daylight: 4 DN read noise, 2000 e⁻ full well.
    fn default() -> Self {
        Self {
            exposure: 1.0,
            read_noise_dn: 4.0,
            full_well_e: 2000.0,
            seed: 0,
        }
    }
}

impl Look {
    /// Every option on, at its defaults.
    pub fn all_on() -> Self {
        Self {
            msaa_samples: 4,
            sun: Some(Sun::default()),
            sky: true,
            textures: true,
            sensor: Some(Sensor::default()),
        }
    }

    /// Checks every field; the error names the field and what was expected.
    pub fn validate(&self) -> Result<(), RenderError> {
        let bad = |field: &str, reason: String| {
            Err(RenderError::Look {
                field: field.to_string(),
                reason,
            })
        };
        if !matches!(self.msaa_samples, 0 | 1 | 4) {
            return bad(
                "msaa_samples",
                format!("expected 1 or 4, got {}", self.msaa_samples),
            );
        }
        if let Some(sun) = &self.sun {
            if !(sun.azimuth_cw_from_north_deg.is_finite()) {
                return bad(
                    "sun.azimuth_cw_from_north_deg",
                    format!(
                        "expected a finite angle, got {}",
                        sun.azimuth_cw_from_north_deg
                    ),
                );
            }
            if !(sun.elevation_deg > 0.0 && sun.elevation_deg <= 90.0) {
                return bad(
                    "sun.elevation_deg",
                    format!(
                        "expected an elevation in (0, 90]°, got {}",
                        sun.elevation_deg
                    ),
                );
            }
            if !(256..=8192).contains(&sun.shadow_map_px) {
                return bad(
                    "sun.shadow_map_px",
                    format!("expected 256…8192 px, got {}", sun.shadow_map_px),
                );
            }
        }
        if let Some(s) = &self.sensor {
            if !(s.exposure.is_finite() && s.exposure > 0.0 && s.exposure <= 100.0) {
                return bad(
                    "sensor.exposure",
                    format!("expected a gain in (0, 100], got {}", s.exposure),
                );
            }
            if !(s.read_noise_dn.is_finite() && (0.0..=255.0).contains(&s.read_noise_dn)) {
                return bad(
                    "sensor.read_noise_dn",
                    format!("expected 0…255 DN, got {}", s.read_noise_dn),
                );
            }
            if !(s.full_well_e.is_finite() && (s.full_well_e == 0.0 || s.full_well_e >= 1.0)) {
                return bad(
                    "sensor.full_well_e",
                    format!(
                        "expected 0 (no shot noise) or at least 1 e⁻, got {}",
                        s.full_well_e
                    ),
                );
            }
        }
        Ok(())
    }

    /// Colour samples per pixel (0 reads as 1).
    pub fn samples(&self) -> u32 {
        self.msaa_samples.max(1)
    }
}
