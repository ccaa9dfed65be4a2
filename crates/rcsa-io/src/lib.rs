//! rcsa-io: file formats. The JSON modal-data format that lets a substructure come from any FE
//! code ([`modal_json`]), the UFF reader ([`uff`]: nodes, modes, FRFs, ASCII and binary) and
//! writer ([`uff_write`]: nodes with normal modes, FRFs), measured receptance matrices from UFF
//! or CSV ([`frf_matrix`]) and FE matrices ([`matrix_market`]).
//!
//! Readers name the file and the culprit (JSON line and column, mode index, node id) in every
//! error; writers never leave a half-written file (they write a temporary file and rename it).

mod atomic;
pub mod error;
pub mod frf_matrix;
pub mod matrix_market;
pub mod modal_json;
pub mod uff;
pub mod uff_modal;
pub mod uff_write;

pub use error::{IoError, Result};
pub use frf_matrix::{read_frf_matrix, FrfMatrix};
pub use matrix_market::{read_dof_map, read_matrix_market, read_nodes_csv, Triplets};
pub use modal_json::{parse_modal_json, read_modal_json, write_modal_json, ModalData, FORMAT};
pub use uff::{parse_uff, read_uff};
pub use uff_modal::read_uff_modal;
pub use uff_write::{write_uff55, write_uff58};
