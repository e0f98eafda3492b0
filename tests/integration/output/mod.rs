//! Output: the Foxglove MCAP read back with the `mcap` Python package; the live view read by a
//! Foxglove WebSocket client.

mod foxglove_readback;
mod live_view;
