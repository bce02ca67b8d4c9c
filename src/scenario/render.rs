//! `[render]`: how the cameras' pictures look — the realism options with their defaults
//! ([`RenderSpec`]), checked against the renderer's own ranges as the spec converts into a
//! [`Look`]. The sensor-noise stream's seed is the run's (`Streams::sensor_noise_seed`).

use serde::{Deserialize, Serialize};
use skytrack_render::{Look, RenderError, Sensor, Sun};

use crate::config::Invalid;

/// `[render]`: the realism options of the rendered frames, all off by default (flat-shaded
/// boxes, a fixed fill light, a uniform sky, an ideal sensor). Lens distortion is a camera's
/// (`uavs[j].camera.distortion`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RenderSpec {
    /// 4× multisampling of the colour image (the id image stays exact).
    pub msaa: bool,
    /// A sun with shadow mapping.
    pub sun: bool,
    /// The sun's azimuth, clockwise from north (deg).
    pub sun_azimuth_deg: f64,
    /// The sun's elevation (deg), in (0, 90].
    pub sun_elevation_deg: f64,
    /// Side of the shadow map (px), 256–8192.
    pub shadow_map_px: u32,
    /// A sky gradient by view direction.
    pub sky: bool,
    /// Varied building colours, facades with windows, roofs and an asphalt ground.
    pub textures: bool,
    /// Sensor shot and read noise.
    pub sensor_noise: bool,
    /// Exposure gain before the 8-bit clip (1: as rendered).
    pub exposure: f64,
    /// Read noise σ (8-bit digital numbers).
    pub read_noise_dn: f64,
    /// Full-well capacity (e⁻ at full scale) setting the shot noise.
    pub full_well_e: f64,
}

impl Default for RenderSpec {
    fn default() -> Self {
        Self {
            msaa: false,
            sun: false,
            sun_azimuth_deg: 135.0,
            sun_elevation_deg: 50.0,
            shadow_map_px: 1024,
            sky: false,
            textures: false,
            sensor_noise: false,
            exposure: 1.0,
            read_noise_dn: 4.0,
            full_well_e: 2000.0,
        }
    }
}

impl RenderSpec {
    /// Everything at its default (off).
    pub fn is_off(&self) -> bool {
        *self == Self::default()
    }

    /// The renderer's realism options with the sensor noise stream seeded by `seed`. Exposure
    /// other than 1 without `sensor_noise` is a noiseless sensor.
    fn look(&self, seed: u64) -> Look {
        let noisy = self.sensor_noise;
        Look {
            sun: self.sun.then_some(self.sun_parameters()),
            sensor: (noisy || self.exposure != 1.0).then_some(Sensor {
                read_noise_dn: if noisy { self.read_noise_dn } else { 0.0 },
                full_well_e: if noisy { self.full_well_e } else { 0.0 },
                ..self.sensor_parameters(seed)
            }),
            ..self.every_parameter()
        }
    }

    /// Every parameter present, whether its option is on or not, so that all are checked.
    fn every_parameter(&self) -> Look {
        Look {
            msaa_samples: if self.msaa { 4 } else { 1 },
            sun: Some(self.sun_parameters()),
            sky: self.sky,
            textures: self.textures,
            sensor: Some(self.sensor_parameters(0)),
        }
    }

    fn sun_parameters(&self) -> Sun {
        Sun {
            azimuth_cw_from_north_deg: self.sun_azimuth_deg,
            elevation_deg: self.sun_elevation_deg,
            shadow_map_px: self.shadow_map_px,
        }
    }

    fn sensor_parameters(&self, seed: u64) -> Sensor {
        Sensor {
            exposure: self.exposure,
            read_noise_dn: self.read_noise_dn,
            full_well_e: self.full_well_e,
            seed,
        }
    }

    /// The key in this table of a [`Look`] field as `Look::validate` names it.
    fn key_of(look_field: &str) -> &'static str {
        match look_field {
            "msaa_samples" => "msaa",
            "sun.azimuth_cw_from_north_deg" => "sun_azimuth_deg",
            "sun.elevation_deg" => "sun_elevation_deg",
            "sun.shadow_map_px" => "shadow_map_px",
            "sensor.exposure" => "exposure",
            "sensor.read_noise_dn" => "read_noise_dn",
            _ => "full_well_e",
        }
    }

    /// Every option on, at the defaults of its parameters.
    pub fn all_on() -> Self {
        Self {
            msaa: true,
            sun: true,
            sky: true,
            textures: true,
            sensor_noise: true,
            ..Self::default()
        }
    }
}

impl TryFrom<&RenderSpec> for Look {
    type Error = Invalid;

    /// Every parameter, whether its option is on or not, against the renderer's own ranges
    /// (`Look::validate`), named by its key in this table. The sensor's seed is left at 0 for
    /// the run to set.
    fn try_from(r: &RenderSpec) -> Result<Self, Invalid> {
        r.every_parameter().validate().map_err(|e| match e {
            RenderError::Look { field, reason } => Invalid::at(RenderSpec::key_of(&field), reason),
            other => Invalid::new(crate::config::KeyPath::root(), "refused by the renderer")
                .caused_by(other),
        })?;
        Ok(r.look(0))
    }
}
