//! The errors of writing outputs: [`OutputError`], and [`PlotError`] for a figure that could
//! not be drawn.

use std::io;
use std::path::PathBuf;

use plotters::drawing::DrawingAreaErrorKind;
use plotters::prelude::{BitMapBackend, DrawingBackend};

/// Why writing a run's outputs failed.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// A file or folder could not be written.
    #[error("writing {}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The cause.
        #[source]
        source: io::Error,
    },
    /// A PNG could not be encoded.
    #[error("encoding {}", path.display())]
    Encode {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: image::ImageError,
    },
    /// A plot could not be drawn.
    #[error("drawing {}", path.display())]
    Plot {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: PlotError,
    },
    /// A summary could not be serialised.
    #[error("serialising {}", path.display())]
    Json {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: serde_json::Error,
    },
}

/// Largest extent a plot axis shows (m, or s): far beyond any world a scenario can describe.
pub const MAX_EXTENT: f64 = 1e9;

/// Why a plot could not be drawn.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// plotters failed.
    #[error("plotting")]
    Draw(#[source] DrawingAreaErrorKind<<BitMapBackend<'static> as DrawingBackend>::ErrorType>),
    /// The data span more than an axis can show.
    #[error("the data span {extent:e} m, more than a plot shows ({MAX_EXTENT:e} m)")]
    Extent {
        /// The extent.
        extent: f64,
    },
}

/// A plotters failure as a [`PlotError`].
pub fn err(
    e: DrawingAreaErrorKind<<BitMapBackend<'static> as DrawingBackend>::ErrorType>,
) -> PlotError {
    PlotError::Draw(e)
}
