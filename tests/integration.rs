//! Every integration test of this package in one binary, a module per file: one link instead
//! of one per file, which was most of CI's time. The allocation-counting tests stay binaries
//! of their own (a global allocator is per process, and other tests would count).

mod daemon_support;
mod detector_support;
mod replay_support;

mod airframe_cli;
mod baseline;
mod daemon_airframe;
mod daemon_commands;
mod daemon_core;
mod daemon_e2e;
mod daemon_hostile;
mod daemon_hostile_sockets;
mod daemon_pymavlink;
mod daemon_signing;
mod daemon_socket;
mod daemon_vehicle;
mod detector_ensemble;
mod detector_inputs;
mod detector_lead;
mod detector_logic;
mod detector_monitor;
mod detector_props;
mod detector_rearm;
mod detector_release;
mod detector_single_rotor;
mod detector_steady;
mod detector_streams;
mod detector_validation;
mod lean_dependencies;
mod packaging;
mod readme_commands;
mod record_survives_sigkill;
mod replay_cli;
mod replay_commands;
mod replay_dataflash;
mod replay_hostile;
mod replay_real;
mod replay_real_setpoints;
mod replay_sim;
mod replay_sim_tlog;
mod replay_sim_ulog;
mod severity;
mod shipped_weights;
mod torque_balance;
