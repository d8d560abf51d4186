//! The [`Table`] trait: a table kind's schema, its encoder and its decoder in one place.
//!
//! Every table poecal writes has one type implementing [`Table`]: the domain codecs
//! ([`super::Registration`], [`super::RunSummary`], [`super::VerificationSummary`],
//! [`super::JointPoses`]) and, for the others, the column-by-column types of
//! [`super::columns`] declared with [`columns!`]. Readers outside `src/table/` (the viewer,
//! the report, the fleet, model export) decode through it and never name a column.

use crate::schema::{self, Schema};
use crate::table::{TableError, bad, bool_column, i64_column, io_err, read_table, str_column};
use polars::prelude::*;
use std::path::Path;

/// A table kind: its schema in `schemas/`, the domain value it holds, and the two directions.
pub trait Table: Sized {
    /// The schema's name (`schemas/<SCHEMA>.toml`, the `poecal.table` metadata key).
    const SCHEMA: &'static str;

    /// The table's columns, in the schema's order.
    fn encode(&self) -> Result<DataFrame, TableError>;

    /// The value of `df` (validated against the schema first, so errors name `path`, the
    /// row and the column); `n_joints` expands the `q_{i}` columns.
    fn decode(df: &DataFrame, n_joints: usize, path: &Path) -> Result<Self, TableError>;

    /// The schema of this table kind.
    fn schema() -> Result<&'static Schema, TableError> {
        Ok(schema::get(Self::SCHEMA)?)
    }

    /// Reads and decodes the table at `path`.
    fn read(path: &Path, n_joints: usize) -> Result<Self, TableError> {
        Self::decode(&read_table(path)?, n_joints, path)
    }
}

/// The values of one column (or, for [`JointColumns`], of the `q_{i}` family) of a
/// [`columns!`] table.
pub trait ColumnValues: Sized {
    fn read(df: &DataFrame, name: &str, n_joints: usize, path: &Path) -> Result<Self, TableError>;
    fn write(&self, name: &str, out: &mut Vec<Column>);
}

fn f64_chunks(df: &DataFrame, name: &str, path: &Path) -> Result<Float64Chunked, TableError> {
    let c = df
        .column(name)
        .map_err(|e| io_err(path, e))?
        .cast(&DataType::Float64)
        .map_err(|e| io_err(path, e))?;
    Ok(c.f64().map_err(|e| io_err(path, e))?.clone())
}

/// Non-null floats; NaN and ±inf are values (NaN is "not measured" in several schemas).
impl ColumnValues for Vec<f64> {
    fn read(df: &DataFrame, name: &str, _: usize, path: &Path) -> Result<Self, TableError> {
        f64_chunks(df, name, path)?
            .iter()
            .enumerate()
            .map(|(row, v)| v.ok_or_else(|| bad(path, row, name, "value is missing".into())))
            .collect()
    }
    fn write(&self, name: &str, out: &mut Vec<Column>) {
        out.push(Column::new(name.into(), self.clone()));
    }
}

impl ColumnValues for Vec<Option<f64>> {
    fn read(df: &DataFrame, name: &str, _: usize, path: &Path) -> Result<Self, TableError> {
        Ok(f64_chunks(df, name, path)?.iter().collect())
    }
    fn write(&self, name: &str, out: &mut Vec<Column>) {
        out.push(Column::new(name.into(), self.clone()));
    }
}

impl ColumnValues for Vec<i64> {
    fn read(df: &DataFrame, name: &str, _: usize, path: &Path) -> Result<Self, TableError> {
        i64_column(df, name, path)
    }
    fn write(&self, name: &str, out: &mut Vec<Column>) {
        out.push(Column::new(name.into(), self.clone()));
    }
}

impl ColumnValues for Vec<Option<i64>> {
    fn read(df: &DataFrame, name: &str, _: usize, path: &Path) -> Result<Self, TableError> {
        let c = df
            .column(name)
            .map_err(|e| io_err(path, e))?
            .cast(&DataType::Int64)
            .map_err(|e| io_err(path, e))?;
        Ok(c.i64().map_err(|e| io_err(path, e))?.iter().collect())
    }
    fn write(&self, name: &str, out: &mut Vec<Column>) {
        out.push(Column::new(name.into(), self.clone()));
    }
}

impl ColumnValues for Vec<String> {
    fn read(df: &DataFrame, name: &str, _: usize, path: &Path) -> Result<Self, TableError> {
        str_column(df, name, path)
    }
    fn write(&self, name: &str, out: &mut Vec<Column>) {
        out.push(Column::new(name.into(), self.clone()));
    }
}

impl ColumnValues for Vec<Option<String>> {
    fn read(df: &DataFrame, name: &str, _: usize, path: &Path) -> Result<Self, TableError> {
        let c = df.column(name).map_err(|e| io_err(path, e))?;
        Ok(c.str()
            .map_err(|e| io_err(path, e))?
            .iter()
            .map(|v| v.map(str::to_string))
            .collect())
    }
    fn write(&self, name: &str, out: &mut Vec<Column>) {
        out.push(Column::new(name.into(), self.clone()));
    }
}

/// Booleans (a null reads as false).
impl ColumnValues for Vec<bool> {
    fn read(df: &DataFrame, name: &str, _: usize, path: &Path) -> Result<Self, TableError> {
        bool_column(df, name, path)
    }
    fn write(&self, name: &str, out: &mut Vec<Column>) {
        out.push(Column::new(name.into(), self.clone()));
    }
}

/// The `q_1 … q_n` columns of a table (rad or m per joint), one vector per joint.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct JointColumns(pub Vec<Vec<f64>>);

impl JointColumns {
    /// The joint vector of row `k`.
    pub fn row(&self, k: usize) -> Vec<f64> {
        self.0.iter().map(|c| c[k]).collect()
    }

    /// Number of joints.
    pub fn len(&self) -> usize {
        self.0.len()
    }

    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
}

impl ColumnValues for JointColumns {
    fn read(df: &DataFrame, _: &str, n_joints: usize, path: &Path) -> Result<Self, TableError> {
        (1..=n_joints)
            .map(|i| Vec::<f64>::read(df, &format!("q_{i}"), n_joints, path))
            .collect::<Result<_, _>>()
            .map(JointColumns)
    }
    fn write(&self, _: &str, out: &mut Vec<Column>) {
        for (i, q) in self.0.iter().enumerate() {
            q.write(&format!("q_{}", i + 1), out);
        }
    }
}

/// The optional `tau_1 … tau_n` family (measured joint torques, N·m or N), one vector per
/// joint; None when the table has none of them.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TorqueColumns(pub Option<Vec<Vec<f64>>>);

impl ColumnValues for TorqueColumns {
    fn read(df: &DataFrame, _: &str, n_joints: usize, path: &Path) -> Result<Self, TableError> {
        let rows = crate::table::torque_matrix(df, n_joints, path)?;
        Ok(TorqueColumns(rows.map(|rows| {
            (0..n_joints)
                .map(|i| rows.iter().map(|t| t[i]).collect())
                .collect()
        })))
    }
    fn write(&self, _: &str, out: &mut Vec<Column>) {
        for (i, t) in self.0.iter().flatten().enumerate() {
            t.write(&format!("tau_{}", i + 1), out);
        }
    }
}

/// The number of joints of a table with a `q_{i}` family: its consecutive `q_1, q_2, …`
/// columns (a reader that has no model, such as the report, decodes with it).
pub fn joints_in(df: &DataFrame) -> usize {
    (1..)
        .take_while(|i| df.schema().contains(&format!("q_{i}")))
        .count()
}

/// Encodes the fields of a [`columns!`] table in order (a field named `q` is the `q_{i}`
/// family; a raw identifier such as `r#type` is the column `type`).
pub(crate) fn column_name(field: &'static str) -> &'static str {
    field.trim_start_matches("r#")
}

/// Declares column-by-column table types: one struct per schema whose fields are its
/// columns (in the schema's order, `Vec` per column), with [`Table`] implemented by
/// validating against the schema and reading each column.
macro_rules! columns {
    ($( $(#[$doc:meta])* $name:ident = $schema:literal { $($field:ident : $ty:ty),* $(,)? } )*) => {
        $(
            $(#[$doc])*
            #[derive(Clone, Debug, Default, PartialEq)]
            pub struct $name { $(pub $field: $ty),* }

            impl $crate::table::codec::Table for $name {
                const SCHEMA: &'static str = $schema;

                fn encode(&self) -> Result<polars::prelude::DataFrame, $crate::table::TableError> {
                    let mut cols = Vec::new();
                    $( $crate::table::codec::ColumnValues::write(
                        &self.$field,
                        $crate::table::codec::table::column_name(stringify!($field)),
                        &mut cols,
                    ); )*
                    $crate::table::frame_from(cols)
                }

                fn decode(
                    df: &polars::prelude::DataFrame,
                    n_joints: usize,
                    path: &std::path::Path,
                ) -> Result<Self, $crate::table::TableError> {
                    $crate::table::validate(df, <Self as $crate::table::codec::Table>::schema()?, n_joints, path)?;
                    Ok($name {
                        $( $field: $crate::table::codec::ColumnValues::read(
                            df,
                            $crate::table::codec::table::column_name(stringify!($field)),
                            n_joints,
                            path,
                        )?, )*
                    })
                }
            }
        )*

        /// The schemas that have a [`columns!`] type.
        pub const SCHEMAS: &[&str] = &[$($schema),*];

        /// Decodes and re-encodes `df` as the [`columns!`] type of `schema` (None for a
        /// schema without one): what the schema test checks every type with.
        #[cfg(test)]
        pub(crate) fn round_trip(
            schema: &str,
            df: &polars::prelude::DataFrame,
            n_joints: usize,
        ) -> Option<Result<polars::prelude::DataFrame, $crate::table::TableError>> {
            use $crate::table::codec::Table;
            match schema {
                $( $schema => Some($name::decode(df, n_joints, std::path::Path::new($schema)).and_then(|t| t.encode())), )*
                _ => None,
            }
        }
    };
}
pub(crate) use columns;

#[cfg(test)]
mod tests {
    use super::super::columns;
    use crate::schema::{self, ColumnType};
    use polars::prelude::*;

    /// The schemas with a hand-written domain codec implementing [`super::Table`].
    const DOMAIN: &[&str] = &[
        "joint_poses",
        "registration",
        "run_summary",
        "verification_summary",
    ];

    /// Two rows of every column of `schema` (a null in the second row of a nullable one).
    fn sample(schema: &str, n_joints: usize) -> DataFrame {
        let s = schema::get(schema).unwrap();
        let cols: Vec<Column> = s
            .columns(n_joints)
            .iter()
            .map(|c| {
                let name = c.name.as_str().into();
                let null = c.spec.nullable;
                match c.spec.dtype {
                    ColumnType::I64 => Column::new(name, [Some(3i64), (!null).then_some(-4)]),
                    ColumnType::F64 => Column::new(name, [Some(0.25f64), (!null).then_some(-0.5)]),
                    ColumnType::Bool => Column::new(name, [true, false]),
                    ColumnType::Str => {
                        let v = c.spec.values.first().cloned().unwrap_or_else(|| "a".into());
                        Column::new(name, [Some(v.clone()), (!null).then_some(v)])
                    }
                }
            })
            .collect();
        DataFrame::new(2, cols).unwrap()
    }

    #[test]
    fn every_written_table_has_a_table_type() {
        let mut have: Vec<&str> = columns::SCHEMAS.iter().chain(DOMAIN).copied().collect();
        have.sort();
        let want: Vec<&str> = schema::table_names()
            .into_iter()
            .filter(|t| !t.starts_with("raw_"))
            .collect();
        assert_eq!(have, want, "every schema poecal writes needs a Table type");
    }

    #[test]
    fn column_types_round_trip_their_schema() {
        for &t in columns::SCHEMAS {
            let df = sample(t, 3);
            let back = columns::round_trip(t, &df, 3).unwrap().unwrap();
            let names = |d: &DataFrame| -> Vec<String> {
                d.get_column_names().iter().map(|n| n.to_string()).collect()
            };
            assert_eq!(names(&back), names(&df), "{t}: columns and order");
            for (a, b) in df.columns().iter().zip(back.columns()) {
                assert_eq!(a.dtype(), b.dtype(), "{t}.{}", a.name());
                assert!(
                    a.as_materialized_series()
                        .equals_missing(b.as_materialized_series()),
                    "{t}.{}: values",
                    a.name()
                );
            }
        }
    }

    #[test]
    fn decoding_names_the_file_and_the_missing_column() {
        let mut df = sample("verification", 0);
        df.drop_in_place("set").unwrap();
        let e = columns::round_trip("verification", &df, 0)
            .unwrap()
            .unwrap_err()
            .to_string();
        assert!(e.contains("verification") && e.contains("'set'"), "{e}");
    }
}
