//! The crate's one error type, on its own so that adapter selection and the renderer both use it
//! without importing each other.

/// Why rendering is not possible or failed.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// No adapter at all.
    #[error(
        "no graphics adapter found (wanted {wanted}). On Debian install Mesa's CPU drivers: \
         `apt-get install libvulkan1 mesa-vulkan-drivers` (Vulkan lavapipe) or \
         `apt-get install libegl1 libgl1-mesa-dri` (GL llvmpipe)"
    )]
    NoAdapter {
        /// The choice that was asked for.
        wanted: String,
    },
    /// Adapters exist, but none is the one asked for.
    #[error(
        "no graphics adapter matches {wanted} (asked by `--adapter` or SKYTRACK_ADAPTER); the \
         adapters found: {}. Give `auto`, `vulkan`, `gl`, or part of one of those names",
        found.join(", ")
    )]
    NoMatch {
        /// The choice that was asked for.
        wanted: String,
        /// Adapters that exist.
        found: Vec<String>,
    },
    /// The device could not be created.
    #[error("creating the device on {adapter}")]
    Device {
        /// The adapter.
        adapter: String,
        /// Why.
        #[source]
        source: wgpu::RequestDeviceError,
    },
    /// An image size the adapter cannot render.
    #[error("image size {width}×{height} px: each side must be 1…{max_side} px on this adapter")]
    Size {
        /// Width (px).
        width: u32,
        /// Height (px).
        height: u32,
        /// The adapter's largest texture side (px).
        max_side: u32,
    },
    /// Waiting for the GPU failed.
    #[error("waiting for the GPU")]
    Poll(#[source] wgpu::PollError),
    /// Mapping a readback buffer failed.
    #[error("mapping a frame for readback")]
    Map(#[source] wgpu::BufferAsyncError),
    /// A mapped readback buffer could not be read.
    #[error("reading a mapped frame")]
    MappedRange(#[source] wgpu::MapRangeError),
    /// A readback buffer's mapping never completed.
    #[error("a frame's readback did not complete")]
    MapIncomplete,
    /// A realism option out of range.
    #[error("render option `{field}`: {reason}")]
    Look {
        /// The option.
        field: String,
        /// What was expected.
        reason: String,
    },
    /// Lens distortion the renderer cannot invert over the image.
    #[error("lens distortion [k1, k2, p1, p2] = {coefficients:?}: {reason}")]
    Distortion {
        /// The coefficients.
        coefficients: [f64; 4],
        /// Why.
        reason: String,
    },
    /// The lock that serialises driver set-up was poisoned by a panic on another thread.
    #[error("the graphics set-up is unusable after a failure on another thread")]
    Poisoned,
    /// The adapter lacks something an option needs.
    #[error("{what} is not supported on {adapter}")]
    Unsupported {
        /// What.
        what: String,
        /// The adapter.
        adapter: String,
    },
}
