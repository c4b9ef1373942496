//! The command-line front end of the `granrheo` binary (argument parsing and commands).

pub mod args;
pub mod bench_lammps;
pub mod commands;
pub mod share;
