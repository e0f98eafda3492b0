//! Velodyne: `convert`, packet decoding and captures, the real HDL-32E and VLP-16 captures.

mod convert;
mod io;
mod kernels;
mod real;
