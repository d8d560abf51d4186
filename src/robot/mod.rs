//! Any robot in, calibrated robot out: URDF import ([`urdf`]), DH tables ([`dh`]) and the
//! calibrated URDF export ([`export`]), on top of the chain math of [`chain`] (URDF-style
//! joints with arbitrary axes ↔ local POE frames). Parsing works on text given by the
//! caller; the command layer reads and writes the files.

pub mod chain;
pub mod dh;
pub mod export;
pub mod urdf;

use crate::lie::Se3;

/// Errors of robot import and export. Every variant names the file; XML errors carry the
/// line (1-based) where the parser gives one.
#[derive(Debug, thiserror::Error)]
pub enum RobotError {
    #[error("{path}:{line}:{col}: malformed XML: {message}")]
    Xml {
        path: String,
        line: u32,
        col: u32,
        message: String,
    },
    #[error(
        "{path}{at}: this is a xacro file ({what}); expand it first: `xacro {path} > robot.urdf` (ROS: `ros2 run xacro xacro …`), then import robot.urdf",
        at = line.map(|l| format!(":{l}")).unwrap_or_default()
    )]
    Xacro {
        path: String,
        line: Option<u32>,
        what: String,
    },
    #[error("{path}:{line}: {message}")]
    Invalid {
        path: String,
        line: u32,
        message: String,
    },
    #[error("{path}: {message}")]
    Chain { path: String, message: String },
    #[error("{path}: row {row}, column '{column}': {message}")]
    Table {
        path: String,
        row: usize,
        column: String,
        message: String,
    },
    #[error("{path}: {message}")]
    Other { path: String, message: String },
}

/// Parses a tool offset "x y z roll pitch yaw" (m, rad; spaces or commas) into T_tip_tool,
/// R = Rz(yaw) Ry(pitch) Rx(roll) like a URDF `<origin>`.
pub fn parse_tool(text: &str) -> Result<[f64; 6], String> {
    let v: Vec<&str> = text
        .split(|c: char| c.is_whitespace() || c == ',')
        .filter(|s| !s.is_empty())
        .collect();
    if v.len() != 6 {
        return Err(format!(
            "--tool \"{text}\": expected 6 numbers \"x y z roll pitch yaw\" (m, rad), found {}",
            v.len()
        ));
    }
    let mut out = [0.0; 6];
    for (o, s) in out.iter_mut().zip(&v) {
        *o = s
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| format!("--tool \"{text}\": '{s}' is not a finite number"))?;
    }
    Ok(out)
}

/// The tool transform of a model's source (identity when none was given).
pub fn tool_of(source: Option<&crate::model::source::ModelSource>) -> Se3 {
    source
        .and_then(|s| s.tool_xyz_rpy)
        .map(chain::xyz_rpy)
        .unwrap_or_else(Se3::identity)
}

/// SHA-256 of bytes as 64 hex digits.
pub fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::Digest;
    let d = sha2::Sha256::digest(bytes);
    d.iter().map(|b| format!("{b:02x}")).collect()
}

/// Local frame names T_0_1 … T_n_n+1.
pub fn frame_names(n_frames: usize) -> Vec<String> {
    (0..n_frames).map(|i| format!("T_{i}_{}", i + 1)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tool_strings() {
        assert_eq!(
            parse_tool("0 0 0.1 0 0 0").unwrap(),
            [0.0, 0.0, 0.1, 0.0, 0.0, 0.0]
        );
        assert_eq!(parse_tool("1,2, 3 ,4 5 6").unwrap()[5], 6.0);
        assert!(parse_tool("0 0 0.1").unwrap_err().contains("expected 6 numbers"));
        assert!(parse_tool("0 0 x 0 0 0").unwrap_err().contains("'x'"));
        // echo -n abc | sha256sum
        assert_eq!(
            sha256_hex(b"abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
    }
}
