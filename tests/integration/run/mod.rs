//! The `run` command on every kind of input (real data, captures, bags, folders, live UDP).

mod data;
mod inputs;
mod live_loss;
mod live_stop;
