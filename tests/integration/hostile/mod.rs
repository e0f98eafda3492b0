//! Hostile input (issue 16): bad files, devices, flags and configurations through the commands.
//! Each must end with a clear error naming what was wrong — never a crash, hang or silent pass.

mod cli;
