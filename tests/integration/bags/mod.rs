//! ROS 2 bags: malformed bags, storage layouts, Nebula's decoded clouds, the real bags.

mod errors;
mod layouts;
mod nebula;
mod real;
