//! The core's integration tests, in one test binary (one link, and every test of every file shares the
//! two cores while the long ones run): each module is one subject, `common` the shared data and fixtures.
//! One module alone: `cargo test --profile ci --test it -- MODULE::`.

mod common;

mod adapt;
mod anatomy;
mod batch;
mod calibrate;
mod degenerate;
mod emg;
mod evaluation;
mod export;
mod face_asset;
mod fuzz;
mod gaps;
mod headband;
mod inversion;
mod io_formats;
mod namefree;
mod prepare;
mod reach;
mod robustness;
mod segments;
mod symmetry;
mod trc;
