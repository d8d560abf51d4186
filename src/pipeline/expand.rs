//! From a pipeline file to stage instances in dependency order: matrix expansion, binding of
//! each stage's tables to its kind's ports, typed parameters, and the checks that run before
//! any stage — unknown kinds, roles and parameters ("did you mean"), duplicate writers,
//! tables used but never written, a table whose schema does not fit the port that reads it,
//! cycles. Instances come out in dependency order (file order among independent ones).

use super::spec::{OneOrMany, Pipeline, SpecError, StageDef, Tables};
use crate::catalog;
use crate::schema;
use crate::stages::{self, Arity, Kind, Port, Renamed};
use crate::text::did_you_mean;
use std::collections::{BTreeMap, BTreeSet};

/// The tables bound to one port.
#[derive(Clone, Debug, PartialEq)]
pub struct Binding {
    pub role: &'static str,
    /// The port's schema (a family port's default member).
    pub schema: &'static str,
    /// Every schema the port takes or writes ([`Port::schemas`]: its family's members).
    pub schemas: &'static [&'static str],
    pub tables: Vec<String>,
}

/// One stage instance after matrix expansion.
#[derive(Clone, Debug, PartialEq)]
pub struct Instance {
    /// `stage` or `stage[key=value,…]`.
    pub name: String,
    pub stage: String,
    pub kind: &'static str,
    /// Every parameter with its value (defaults filled in).
    pub params: toml::Table,
    pub inputs: Vec<Binding>,
    pub outputs: Vec<Binding>,
    pub line: usize,
    /// The matrix family the instance belongs to (its stage's name), when its matrix sweeps
    /// a numeric key (a series over sizes or repeats, such as the paper's Exp. 2): readers
    /// record such runs but leave them out of overviews. None for a single instance and for
    /// a matrix over names only (`index = ["O1", "O2"]`: runs to compare one by one).
    pub family: Option<String>,
}

impl Instance {
    /// The input tables, in port order.
    pub fn uses(&self) -> impl Iterator<Item = &String> {
        self.inputs.iter().flat_map(|b| b.tables.iter())
    }

    /// The output tables, in port order.
    pub fn writes(&self) -> impl Iterator<Item = &String> {
        self.outputs.iter().flat_map(|b| b.tables.iter())
    }

    /// Hash of everything that defines the instance: kind, resolved parameters, tables.
    pub fn definition_hash(&self) -> String {
        let uses: Vec<&str> = self.uses().map(|s| s.as_str()).collect();
        let writes: Vec<&str> = self.writes().map(|s| s.as_str()).collect();
        catalog::hash_str(&format!(
            "{}|{}|{}|{}",
            self.kind,
            self.params,
            uses.join(","),
            writes.join(",")
        ))
    }
}

fn value_text(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

fn port_list(ports: &[Port]) -> String {
    if ports.is_empty() {
        return "none".into();
    }
    ports
        .iter()
        .map(|p| match p.arity {
            Arity::One => p.role.to_string(),
            Arity::Optional => format!("{} (optional)", p.role),
            Arity::Many => format!("{} (one or more)", p.role),
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// Binds a list of tables to ports in order: `One` and `Optional` ports take one table each
/// (optional ones may be left off at the end), a `Many` port takes the rest.
fn bind_list(ports: &'static [Port], list: &[String], what: &str) -> Result<Vec<Binding>, String> {
    let mut out = Vec::new();
    let mut rest = list;
    for p in ports {
        let take = match p.arity {
            Arity::Many => rest.len(),
            Arity::One | Arity::Optional => rest.len().min(1),
        };
        if take == 0 && p.arity != Arity::Optional {
            return Err(format!(
                "`{what}` lists {} tables, but the kind's ports are: {}",
                list.len(),
                port_list(ports)
            ));
        }
        if take > 0 {
            out.push(Binding {
                role: p.role,
                schema: p.schema,
                schemas: p.schemas(),
                tables: rest[..take].to_vec(),
            });
        }
        rest = &rest[take..];
    }
    if !rest.is_empty() {
        return Err(format!(
            "`{what}` lists {} tables, but the kind's ports are: {}",
            list.len(),
            port_list(ports)
        ));
    }
    Ok(out)
}

/// Binds a table of role = table(s) to ports.
fn bind_roles(
    ports: &'static [Port],
    renamed: &[Renamed],
    roles: &BTreeMap<String, OneOrMany>,
    what: &str,
) -> Result<Vec<Binding>, String> {
    if let Some(r) = roles.keys().find(|r| !ports.iter().any(|p| p.role == r.as_str())) {
        // A role the kind had before its ports became families says what took it over.
        if let Some(moved) = stages::renamed_role(r, ports, renamed) {
            return Err(format!(
                "`{what}` names role '{r}': {moved}; the kind's ports are: {}",
                port_list(ports)
            ));
        }
        let hint = did_you_mean(r, ports.iter().map(|p| p.role))
            .map(|s| format!(" (did you mean '{s}'?)"))
            .unwrap_or_default();
        return Err(format!(
            "`{what}` names role '{r}'{hint}; the kind's ports are: {}",
            port_list(ports)
        ));
    }
    let mut out = Vec::new();
    for p in ports {
        match (roles.get(p.role).map(|t| t.names()), p.arity) {
            (None, Arity::Optional) => {}
            (None, _) => return Err(format!("`{what}` gives no table for port '{}'", p.role)),
            (Some(t), Arity::One | Arity::Optional) if t.len() != 1 => {
                return Err(format!(
                    "`{what}`: port '{}' takes one table, {} given",
                    p.role,
                    t.len()
                ));
            }
            (Some(t), _) => out.push(Binding {
                role: p.role,
                schema: p.schema,
                schemas: p.schemas(),
                tables: t,
            }),
        }
    }
    Ok(out)
}

fn bind(
    ports: &'static [Port],
    renamed: &[Renamed],
    tables: &Tables,
    what: &str,
) -> Result<Vec<Binding>, String> {
    match tables {
        Tables::List(list) => bind_list(ports, list, what),
        Tables::Roles(roles) => bind_roles(ports, renamed, roles, what),
    }
}

/// The combinations of a matrix (cartesian product over its sorted keys).
fn combinations(
    matrix: &BTreeMap<String, Vec<toml::Value>>,
) -> Result<Vec<Vec<(String, toml::Value)>>, String> {
    let mut combos: Vec<Vec<(String, toml::Value)>> = vec![vec![]];
    for (k, vals) in matrix {
        if vals.is_empty() {
            return Err(format!("matrix '{k}' has no values"));
        }
        combos = combos
            .into_iter()
            .flat_map(|c| {
                vals.iter().map(move |v| {
                    let mut c = c.clone();
                    c.push((k.clone(), v.clone()));
                    c
                })
            })
            .collect();
    }
    Ok(combos)
}

/// The instances of one `[[stage]]` (one per matrix combination).
fn expand_stage(d: &StageDef, line: usize, origin: &str) -> Result<Vec<Instance>, SpecError> {
    let at = |message: String| SpecError::Stage {
        origin: origin.to_string(),
        line,
        stage: d.name.clone(),
        message,
    };
    let kind: &'static dyn Kind = stages::kind(&d.kind).ok_or_else(|| {
        let names = stages::KINDS.iter().map(|k| k.name());
        let hint = did_you_mean(&d.kind, names.clone())
            .map(|s| format!(" (did you mean '{s}'?)"))
            .unwrap_or_default();
        at(format!(
            "unknown kind '{}'{hint}; kinds are {}",
            d.kind,
            names.collect::<Vec<_>>().join(", ")
        ))
    })?;
    if d.writes.is_empty() {
        return Err(at(format!(
            "declares no `writes` (kind '{}' writes {})",
            d.kind,
            port_list(kind.outputs())
        )));
    }
    let known: Vec<&str> = kind.param_docs().iter().map(|p| p.name).collect();
    let mut out = Vec::new();
    for combo in combinations(&d.matrix).map_err(at)? {
        let subst = |s: &str| {
            let mut s = s.to_string();
            for (k, v) in &combo {
                s = s.replace(&format!("{{{k}}}"), &value_text(v));
            }
            s
        };
        let subst_tables = |t: &Tables| match t {
            Tables::List(l) => Tables::List(l.iter().map(|x| subst(x)).collect()),
            Tables::Roles(m) => Tables::Roles(
                m.iter()
                    .map(|(r, v)| {
                        let v = match v {
                            OneOrMany::One(s) => OneOrMany::One(subst(s)),
                            OneOrMany::Many(l) => OneOrMany::Many(l.iter().map(|x| subst(x)).collect()),
                        };
                        (r.clone(), v)
                    })
                    .collect(),
            ),
        };
        // Matrix keys name the instances and fill `{key}` in table names; a key that is also
        // a parameter of the kind sets that parameter.
        let mut params = d.params.clone();
        for (k, v) in &combo {
            if known.contains(&k.as_str()) {
                params.insert(k.clone(), v.clone());
            }
        }
        let params = kind.resolve(&params).map_err(|source| SpecError::Param {
            origin: origin.to_string(),
            line,
            stage: d.name.clone(),
            source,
        })?;
        let name = if combo.is_empty() {
            d.name.clone()
        } else {
            let tags: Vec<String> = combo
                .iter()
                .map(|(k, v)| format!("{k}={}", value_text(v)))
                .collect();
            format!("{}[{}]", d.name, tags.join(","))
        };
        let outputs = bind(
            kind.outputs(),
            kind.renamed_outputs(),
            &subst_tables(&d.writes),
            "writes",
        )
        .map_err(at)?;
        let raw: Vec<String> = match &d.writes {
            Tables::List(l) => l.clone(),
            Tables::Roles(m) => m.values().flat_map(|v| v.names()).collect(),
        };
        let varying = d.matrix.values().any(|v| v.len() > 1);
        if varying && outputs.iter().flat_map(|b| &b.tables).any(|t| raw.contains(t)) {
            return Err(at(
                "a matrix stage must put its matrix keys, e.g. {index}, in every table it writes".into(),
            ));
        }
        let inputs = bind(
            kind.inputs(),
            kind.renamed_inputs(),
            &subst_tables(&d.uses),
            "uses",
        )
        .map_err(at)?;
        let family = d
            .matrix
            .values()
            .any(|v| v.len() > 1 && v.iter().all(|x| x.is_integer()))
            .then(|| d.name.clone());
        out.push(Instance {
            name,
            stage: d.name.clone(),
            kind: kind.name(),
            params,
            inputs,
            outputs,
            line,
            family,
        });
    }
    Ok(out)
}

/// `uses` entries with one '*' stand for every written table that matches, in order.
fn expand_globs(instances: &mut [Instance], origin: &str) -> Result<(), SpecError> {
    let written: Vec<String> = instances.iter().flat_map(|i| i.writes().cloned()).collect();
    for inst in instances.iter_mut() {
        for b in inst.inputs.iter_mut() {
            let mut tables = Vec::new();
            for u in &b.tables {
                let Some((pre, post)) = u.split_once('*') else {
                    tables.push(u.clone());
                    continue;
                };
                let before = tables.len();
                tables.extend(
                    written
                        .iter()
                        .filter(|w| {
                            w.len() >= pre.len() + post.len() && w.starts_with(pre) && w.ends_with(post)
                        })
                        .cloned(),
                );
                if tables.len() == before {
                    return Err(SpecError::Stage {
                        origin: origin.into(),
                        line: inst.line,
                        stage: inst.name.clone(),
                        message: format!("no table matches '{u}'"),
                    });
                }
            }
            b.tables = tables;
        }
    }
    Ok(())
}

/// Checks writers (one per table), that every used table is written, and that the schema
/// written fits the port that reads it. Returns each table's writer (instance index).
fn check_tables(instances: &[Instance], origin: &str) -> Result<BTreeMap<String, usize>, SpecError> {
    let at = |inst: &Instance, message: String| SpecError::Stage {
        origin: origin.into(),
        line: inst.line,
        stage: inst.name.clone(),
        message,
    };
    let mut writer: BTreeMap<String, (usize, &'static [&'static str])> = BTreeMap::new();
    for (i, inst) in instances.iter().enumerate() {
        for b in &inst.outputs {
            for t in &b.tables {
                if let Some((j, _)) = writer.insert(t.clone(), (i, b.schemas)) {
                    let other = &instances[j];
                    return Err(at(
                        inst,
                        format!(
                            "table '{t}' is also written by '{}' (line {})",
                            other.name, other.line
                        ),
                    ));
                }
            }
        }
    }
    for inst in instances {
        for b in &inst.inputs {
            if b.tables.len() > 1 && !matches!(port_arity(inst, b.role), Some(Arity::Many)) {
                return Err(at(
                    inst,
                    format!("port '{}' takes one table, {} given", b.role, b.tables.len()),
                ));
            }
            for t in &b.tables {
                let Some(&(w, written)) = writer.get(t) else {
                    let hint = did_you_mean(t, writer.keys().map(|s| s.as_str()))
                        .map(|s| format!(" (did you mean '{s}'?)"))
                        .unwrap_or_default();
                    return Err(at(inst, format!("uses table '{t}', which no stage writes{hint}")));
                };
                // A family output is of one of its members (which one, the kind says when it
                // runs): the table fits when some member written provides some member read.
                let fits = written.iter().any(|w| {
                    b.schemas.iter().any(|n| match (schema::get(w), schema::get(n)) {
                        (Ok(have), Ok(need)) => have.provides(need),
                        _ => true,
                    })
                });
                if !fits {
                    return Err(at(
                        inst,
                        format!(
                            "port '{}' needs a {} table, but '{t}' is a {} table (written by '{}')",
                            b.role,
                            b.schemas.join(" or "),
                            written.join(" or "),
                            instances[w].name
                        ),
                    ));
                }
            }
        }
    }
    Ok(writer.into_iter().map(|(t, (i, _))| (t, i)).collect())
}

fn port_arity(inst: &Instance, role: &str) -> Option<Arity> {
    stages::kind(inst.kind)?
        .inputs()
        .iter()
        .find(|p| p.role == role)
        .map(|p| p.arity)
}

/// Topological order (Kahn), file order among ready instances.
fn order(
    instances: Vec<Instance>,
    writer: &BTreeMap<String, usize>,
    origin: &str,
) -> Result<Vec<Instance>, SpecError> {
    let n = instances.len();
    let deps: Vec<BTreeSet<usize>> = instances
        .iter()
        .map(|inst| inst.uses().filter_map(|t| writer.get(t).copied()).collect())
        .collect();
    let mut done = vec![false; n];
    let mut order = Vec::with_capacity(n);
    while order.len() < n {
        match (0..n).find(|&i| !done[i] && deps[i].iter().all(|&d| done[d])) {
            Some(i) => {
                done[i] = true;
                order.push(i);
            }
            None => {
                let stuck: Vec<String> = (0..n)
                    .filter(|&i| !done[i])
                    .map(|i| format!("'{}' (line {})", instances[i].name, instances[i].line))
                    .collect();
                return Err(SpecError::Graph {
                    origin: origin.into(),
                    message: format!("the stages form a cycle: {}", stuck.join(", ")),
                });
            }
        }
    }
    let mut slots: Vec<Option<Instance>> = instances.into_iter().map(Some).collect();
    Ok(order.into_iter().filter_map(|i| slots[i].take()).collect())
}

/// Expands matrices, binds ports, resolves parameters, checks the graph and orders the
/// instances.
pub fn expand_and_check(p: &Pipeline, origin: &str) -> Result<Vec<Instance>, SpecError> {
    let mut instances = Vec::new();
    let mut seen = BTreeSet::new();
    for spanned in &p.stage {
        let line = super::spec::line_of(&p.source, spanned.span().start);
        let d = spanned.get_ref();
        if !seen.insert(d.name.clone()) {
            return Err(SpecError::Stage {
                origin: origin.into(),
                line,
                stage: d.name.clone(),
                message: "a stage with this name already exists".into(),
            });
        }
        instances.extend(expand_stage(d, line, origin)?);
    }
    expand_globs(&mut instances, origin)?;
    let writer = check_tables(&instances, origin)?;
    order(instances, &writer, origin)
}

#[cfg(test)]
mod tests {
    use super::super::spec::{apply_overrides, parse};
    use super::*;

    const OK: &str = r#"
name = "t"
session = "s.toml"

[[stage]]
name = "ingest"
kind = "ingest"
writes = ["joints", "tracker", "quarantine"]

[[stage]]
name = "sel"
kind = "select"
uses = ["pool"]
writes = ["selection_{index}", "history_{index}"]
matrix = { index = ["O1", "O2"] }

[[stage]]
name = "split"
kind = "split"
uses = ["measured"]
writes = ["pool", "ver"]

[[stage]]
name = "reg"
kind = "register"
uses = ["poses"]
writes = ["registration", "measured"]

[[stage]]
name = "poses"
kind = "poses"
uses = ["joints", "tracker"]
writes = ["poses", "pq"]
"#;

    fn check(text: &str) -> Result<Vec<Instance>, String> {
        expand_and_check(&parse(text, "t.toml").map_err(|e| e.to_string())?, "t.toml")
            .map_err(|e| e.to_string())
    }

    #[test]
    fn expands_matrices_and_orders_by_dependency() {
        let inst = check(OK).unwrap();
        let names: Vec<&str> = inst.iter().map(|i| i.name.as_str()).collect();
        assert_eq!(
            names,
            vec![
                "ingest",
                "poses",
                "reg",
                "split",
                "sel[index=O1]",
                "sel[index=O2]"
            ]
        );
        assert_eq!(
            inst[4].writes().collect::<Vec<_>>(),
            vec!["selection_O1", "history_O1"]
        );
        assert_eq!(inst[4].params["index"].as_str(), Some("O1"));
        // Parameters are resolved: every one has its value.
        assert_eq!(inst[4].params["population"].as_integer(), Some(200));
        assert_eq!(inst[4].inputs[0].role, "pool");
    }

    #[test]
    fn rejects_bad_pipelines_naming_the_line() {
        let e = check(&OK.replace("kind = \"split\"", "kind = \"splt\"")).unwrap_err();
        assert!(
            e.contains("t.toml:17") && e.contains("did you mean 'split'"),
            "{e}"
        );
        let e =
            check(&OK.replace("matrix = { index", "params = { seeed = 3 }\nmatrix = { index")).unwrap_err();
        assert!(
            e.contains("parameter 'seeed'") && e.contains("did you mean 'seed'"),
            "{e}"
        );
        let e = check(&OK.replace(
            "matrix = { index",
            "params = { population = \"many\" }\nmatrix = { index",
        ))
        .unwrap_err();
        assert!(
            e.contains("t.toml:10")
                && e.contains("parameter 'population'")
                && e.contains("expected a non-negative integer"),
            "{e}"
        );
        let e = check(&OK.replace(
            "matrix = { index",
            "params = { mutation = 2.0 }\nmatrix = { index",
        ))
        .unwrap_err();
        assert!(e.contains("parameter 'mutation'") && e.contains("[0, 1]"), "{e}");
        let e = check(&OK.replace(
            "writes = [\"poses\", \"pq\"]",
            "writes = [\"poses\", \"quarantine\"]",
        ))
        .unwrap_err();
        assert!(e.contains("table 'quarantine' is also written by"), "{e}");
        let e = check(&OK.replace("uses = [\"measured\"]", "uses = [\"measurd\"]")).unwrap_err();
        assert!(
            e.contains("which no stage writes") && e.contains("did you mean 'measured'"),
            "{e}"
        );
        let e = check(&OK.replace("uses = [\"measured\"]", "uses = [\"pool\"]")).unwrap_err();
        assert!(e.contains("cycle"), "{e}");
        // A table of the wrong schema for the port that reads it.
        let e = check(&OK.replace("uses = [\"measured\"]", "uses = [\"registration\"]")).unwrap_err();
        assert!(
            e.contains("port 'measurements' needs a measured_poses or measured_points table")
                && e.contains("registration table"),
            "{e}"
        );
        // Wrong number of tables, unknown role.
        let e = check(&OK.replace("uses = [\"joints\", \"tracker\"]", "uses = [\"joints\"]")).unwrap_err();
        assert!(
            e.contains("`uses` lists 1 tables") && e.contains("joints, tracker"),
            "{e}"
        );
        let e = check(&OK.replace(
            "uses = [\"joints\", \"tracker\"]",
            "uses = { joints = \"joints\", trackr = \"tracker\" }",
        ))
        .unwrap_err();
        assert!(
            e.contains("role 'trackr'") && e.contains("did you mean 'tracker'"),
            "{e}"
        );
        let e = check(&OK.replace(
            "writes = [\"selection_{index}\", \"history_{index}\"]",
            "writes = [\"selection_{index}\", \"history\"]",
        ))
        .unwrap_err();
        assert!(e.contains("must put its matrix keys"), "{e}");
    }

    /// An output name that is not one of the kind's ports (a misspelled role in `writes`) is
    /// an error naming the pipeline file and the stage's line, never a table dropped.
    #[test]
    fn a_misspelled_output_name_fails_with_the_file_and_line() {
        let text = OK.replace(
            "writes = [\"poses\", \"pq\"]",
            "writes = { poses = \"poses\", poses_quarantin = \"pq\" }",
        );
        let e = check(&text).unwrap_err();
        // The line of the stage's `[[stage]]` header, counted in the file.
        let line = text
            .lines()
            .position(|l| l == "name = \"poses\"")
            .expect("the poses stage");
        assert!(e.starts_with(&format!("t.toml:{line}: stage 'poses'")), "{e}");
        assert!(
            e.contains("`writes` names role 'poses_quarantin'")
                && e.contains("did you mean 'poses_quarantine'"),
            "{e}"
        );
    }

    /// A bundled pipeline that binds a role a family port took over fails with the file,
    /// the stage's line and the new role.
    #[test]
    fn an_old_role_name_fails_with_the_file_line_and_new_role() {
        let points = include_str!("../../pipelines/points.toml");
        let origin = "pipelines/points.toml";
        let ok = expand_and_check(&parse(points, origin).unwrap(), origin);
        assert!(ok.is_ok(), "{:?}", ok.err());
        let text = points.replacen(
            "verification = \"verification_poses\", pool = \"pool\", selection = \"selection\", marker_offsets",
            "verification_points = \"verification_poses\", pool = \"pool\", selection = \"selection\", marker_offsets",
            1,
        );
        assert_ne!(text, points);
        let e = expand_and_check(&parse(&text, origin).unwrap(), origin)
            .unwrap_err()
            .to_string();
        let line = text
            .lines()
            .position(|l| l == "name = \"verify\"")
            .expect("the verify stage");
        assert!(e.starts_with(&format!("{origin}:{line}: stage 'verify'")), "{e}");
        assert!(
            e.contains(
                "`uses` names role 'verification_points': 'verification_points' is now 'verification' (one port for poses or points)"
            ),
            "{e}"
        );
        // An old output role too (split's pool_points).
        let text = points.replace("writes = { pool = \"pool\"", "writes = { pool_points = \"pool\"");
        let e = expand_and_check(&parse(&text, origin).unwrap(), origin)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("stage 'split'")
                && e.contains("'pool_points' is now 'pool' (one port for poses or points)"),
            "{e}"
        );
    }

    /// A matrix over a numeric key makes a family; one over names does not.
    #[test]
    fn matrix_families_are_marked_when_expanded() {
        let text = OK
            .replace(
                "matrix = { index = [\"O1\", \"O2\"] }",
                "matrix = { index = [\"O1\", \"O2\"], seed = [1, 2] }",
            )
            .replace(
                "\"selection_{index}\", \"history_{index}\"",
                "\"selection_{index}_{seed}\", \"history_{index}_{seed}\"",
            );
        let fam: Vec<Option<String>> = check(&text)
            .unwrap()
            .into_iter()
            .filter(|i| i.stage == "sel")
            .map(|i| i.family)
            .collect();
        assert_eq!(fam, vec![Some("sel".to_string()); 4]);
        let named = check(OK).unwrap();
        assert!(
            named.iter().all(|i| i.family.is_none()),
            "a matrix over names is no family"
        );
    }

    #[test]
    fn roles_by_name_bind_like_lists() {
        let a = check(OK).unwrap();
        let b = check(&OK.replace(
            "uses = [\"joints\", \"tracker\"]",
            "uses = { tracker = \"tracker\", joints = \"joints\" }",
        ))
        .unwrap();
        assert_eq!(a, b);
        assert_eq!(a[1].definition_hash(), b[1].definition_hash());
    }

    #[test]
    fn overrides_apply_to_named_stages() {
        let mut p = parse(OK, "t.toml").unwrap();
        apply_overrides(&mut p, &["split.verify=10".into(), "split.seed=4".into()]).unwrap();
        let d = p
            .stage
            .iter()
            .find(|d| d.get_ref().name == "split")
            .unwrap()
            .get_ref();
        assert_eq!(d.params["verify"].as_integer(), Some(10));
        let e = apply_overrides(&mut p, &["spilt.verify=1".into()])
            .unwrap_err()
            .to_string();
        assert!(e.contains("did you mean 'split'"), "{e}");
    }
}
