//! Opening a session: its `session.toml`, its folder and its model, checked against each
//! other — what the pipeline runner and the single-stage commands start from.

use super::{IngestError, SessionFile};
use crate::model::{Model, ModelError};
use std::path::{Path, PathBuf};

/// Why a session could not be opened.
#[derive(Debug, thiserror::Error)]
pub enum OpenError {
    #[error(transparent)]
    Ingest(#[from] IngestError),
    #[error(transparent)]
    Model(#[from] ModelError),
}

/// An opened session.
#[derive(Debug)]
pub struct Session {
    /// The session file.
    pub path: PathBuf,
    /// Its folder, which the paths it names are relative to.
    pub dir: PathBuf,
    pub file: SessionFile,
    /// The model file it names, and the model.
    pub model_path: PathBuf,
    pub model: Model,
}

impl Session {
    /// Reads the session file and its model and checks that they fit (one joint column per
    /// joint); with `logs`, also that the logs it names are there and usable
    /// ([`super::check_logs`]).
    pub fn open(path: &Path, logs: bool) -> Result<Session, OpenError> {
        let file = SessionFile::load(path)?;
        if logs {
            super::check_logs(path, &file)?;
        }
        let (model_path, model) = super::load_model(path, &file)?;
        file.check_model(&model, &model_path, path)?;
        Ok(Session {
            path: path.to_path_buf(),
            dir: path.parent().unwrap_or(Path::new(".")).to_path_buf(),
            file,
            model_path,
            model,
        })
    }
}
