//! Frame interpolation of rendered quintuplets, and image metrics.
