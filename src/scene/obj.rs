//! OBJ/MTL import (tobj). Face i of the file becomes polygon i; see
//! [`load_obj`].

use super::Scene;
use std::path::{Path, PathBuf};

/// Why an OBJ/MTL file could not be imported.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ObjError {
    /// The file could not be read.
    #[error("{path}: cannot read: {message}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's reason.
        message: String,
    },
    /// The file is malformed.
    #[error("{path}: {message}")]
    Malformed {
        /// The file.
        path: PathBuf,
        /// What was expected and where.
        message: String,
    },
}

/// Loads an OBJ file and its MTL libraries into a new scene. Warnings
/// (split faces, missing materials) are in the scene's diagnostics.
pub fn load_obj(path: &Path) -> Result<Scene, ObjError> {
    Err(ObjError::Malformed {
        path: path.to_path_buf(),
        message: "OBJ import is not built yet".into(),
    })
}
