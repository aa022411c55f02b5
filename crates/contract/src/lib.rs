//! The data contract of quintet's two products, in one place: the quintuplet dataset and the
//! layered synthetic flow set (`docs/dataset-format.md`). Every channel name, pixel type and
//! contract constant is spelt here and nowhere else; the generator, the interpolation crate,
//! flowgen and (through `quintet contract --json`) the Python loader take them from here, and
//! a test holds the doc's tables to [`channels`].

pub mod channels;
pub mod constants;
pub mod exr_read;
pub mod exr_write;
pub mod flow_colour;
pub mod records;
pub mod surface_class;

pub use channels::{ChannelGroup, Frames, PixelType};
pub use constants::*;
pub use records::{sample_path, DatasetCard, ManifestEntry, RejectionRecord, SampleRecord};
pub use surface_class::SurfaceClass;
