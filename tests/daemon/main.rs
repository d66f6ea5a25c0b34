//! The companion daemon over real UDP sockets on 127.0.0.1 (ports from 0) against the
//! in-process 6-DOF SITL: end-to-end flights, the ground-station protocol, faults.

mod ardupilot;
mod bad_radio;
mod binary;
mod calibrate;
mod citizen;
mod e2e;
mod fault_proxy;
mod faults;
mod ground_link;
mod hold_watch;
mod identify;
mod links;
mod origin;
mod pilot;
mod pymavlink;
mod replan;
mod soak;
mod support;
mod timing;
