//! Output: the Foxglove MCAP read back with the `mcap` Python package.

mod foxglove_readback;
