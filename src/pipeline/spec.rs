//! Pipeline files: parsing (with line numbers for errors), `--set` overrides, matrix
//! expansion and the checks that run before any stage: unknown kinds and params, duplicate
//! writers, tables used but never written, cycles. Instances come out in dependency order
//! (file order among independent ones).

use crate::stages;
use serde::Deserialize;
use std::collections::{BTreeMap, BTreeSet};

/// A parsed pipeline file.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Pipeline {
    pub name: String,
    #[serde(default)]
    pub description: String,
    /// The session's session.toml, relative to the pipeline file.
    pub session: String,
    pub stage: Vec<toml::Spanned<StageDef>>,
    #[serde(skip)]
    pub source: String,
}

/// One `[[stage]]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StageDef {
    pub name: String,
    pub kind: String,
    #[serde(default)]
    pub params: toml::Table,
    #[serde(default)]
    pub uses: Vec<String>,
    #[serde(default)]
    pub writes: Vec<String>,
    /// Lists to expand over: one instance per combination. Keys fill `{key}` in table names
    /// and set the parameter of the same name when the kind has one.
    #[serde(default)]
    pub matrix: BTreeMap<String, Vec<toml::Value>>,
}

/// One stage instance after matrix expansion.
#[derive(Clone, Debug, PartialEq)]
pub struct Instance {
    /// `stage` or `stage[key=value,…]`.
    pub name: String,
    pub stage: String,
    pub kind: String,
    pub params: toml::Table,
    pub uses: Vec<String>,
    pub writes: Vec<String>,
    pub line: usize,
}

impl Instance {
    /// Hash of everything that defines the instance.
    pub fn definition_hash(&self) -> String {
        let text = format!(
            "{}|{}|{}|{}",
            self.kind,
            toml::to_string(&self.params).unwrap_or_default(),
            self.uses.join(","),
            self.writes.join(",")
        );
        format!(
            "{:016x}",
            super::lock::fnv1a(text.as_bytes(), super::lock::FNV_OFFSET)
        )
    }
}

fn line_of(source: &str, offset: usize) -> usize {
    source[..offset.min(source.len())].matches('\n').count() + 1
}

/// Parses a pipeline file.
pub fn parse(text: &str, origin: &str) -> Result<Pipeline, String> {
    let mut p: Pipeline = toml::from_str(text).map_err(|e| format!("{origin}: {e}"))?;
    p.source = text.to_string();
    Ok(p)
}

/// Applies `stage.param=value` overrides (value parsed as TOML, else taken as a string).
pub fn apply_overrides(p: &mut Pipeline, set: &[String]) -> Result<(), String> {
    for s in set {
        let (lhs, value) = s
            .split_once('=')
            .ok_or_else(|| format!("--set {s}: expected stage.param=value"))?;
        let (stage, param) = lhs
            .split_once('.')
            .ok_or_else(|| format!("--set {s}: expected stage.param=value"))?;
        let v: toml::Value = format!("v = {value}")
            .parse::<toml::Table>()
            .ok()
            .and_then(|t| t.get("v").cloned())
            .unwrap_or_else(|| toml::Value::String(value.to_string()));
        let names: Vec<String> = p.stage.iter().map(|d| d.get_ref().name.clone()).collect();
        let def = p
            .stage
            .iter_mut()
            .find(|d| d.get_ref().name == stage)
            .ok_or_else(|| {
                let hint = stages::did_you_mean(stage, names.iter().map(|s| s.as_str()))
                    .map(|s| format!(" (did you mean '{s}'?)"))
                    .unwrap_or_default();
                format!("--set {s}: no stage named '{stage}'{hint}")
            })?;
        def.get_mut().params.insert(param.to_string(), v);
    }
    Ok(())
}

fn value_text(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// Expands matrices, checks the graph and orders the instances.
pub fn expand_and_check(p: &Pipeline, origin: &str) -> Result<Vec<Instance>, String> {
    let kinds = stages::kinds();
    let mut instances = Vec::new();
    let mut seen_stage = BTreeSet::new();
    for spanned in &p.stage {
        let line = line_of(&p.source, spanned.span().start);
        let d = spanned.get_ref();
        let at = |msg: String| format!("{origin}:{line}: stage '{}': {msg}", d.name);
        if !seen_stage.insert(d.name.clone()) {
            return Err(at("a stage with this name already exists".into()));
        }
        let Some(kind) = kinds.iter().find(|k| k.name == d.kind) else {
            let hint = stages::did_you_mean(&d.kind, kinds.iter().map(|k| k.name))
                .map(|s| format!(" (did you mean '{s}'?)"))
                .unwrap_or_default();
            let all: Vec<&str> = kinds.iter().map(|k| k.name).collect();
            return Err(at(format!(
                "unknown kind '{}'{hint}; kinds are {}",
                d.kind,
                all.join(", ")
            )));
        };
        let known: Vec<&str> = kind.params.iter().map(|p| p.0).collect();
        for key in d.params.keys() {
            if !known.contains(&key.as_str()) {
                let hint = stages::did_you_mean(key, known.iter().copied())
                    .map(|s| format!(" (did you mean '{s}'?)"))
                    .unwrap_or_default();
                return Err(at(format!(
                    "unknown parameter '{key}' for kind '{}'{hint}; its parameters are: {}",
                    d.kind,
                    if known.is_empty() {
                        "none".to_string()
                    } else {
                        known.join(", ")
                    }
                )));
            }
        }
        if d.writes.is_empty() {
            return Err(at(format!(
                "declares no `writes` (kind '{}' writes {})",
                d.kind,
                kind.writes.join(", ")
            )));
        }
        if !kind.writes.iter().any(|w| w.ends_with('…')) && d.writes.len() != kind.writes.len() {
            return Err(at(format!(
                "`writes` lists {} tables but kind '{}' writes {} ({})",
                d.writes.len(),
                d.kind,
                kind.writes.len(),
                kind.writes.join(", ")
            )));
        }
        let fixed_uses = !kind.uses.iter().any(|u| u.ends_with('…'));
        if fixed_uses && d.uses.len() != kind.uses.len() {
            return Err(at(format!(
                "`uses` lists {} tables but kind '{}' reads {} ({})",
                d.uses.len(),
                d.kind,
                kind.uses.len(),
                if kind.uses.is_empty() {
                    "none".to_string()
                } else {
                    kind.uses.join(", ")
                }
            )));
        }
        // Matrix: cartesian product over sorted keys.
        let mut combos: Vec<Vec<(String, toml::Value)>> = vec![vec![]];
        for (k, vals) in &d.matrix {
            if vals.is_empty() {
                return Err(at(format!("matrix '{k}' has no values")));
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
        for combo in combos {
            let subst = |s: &str| {
                let mut s = s.to_string();
                for (k, v) in &combo {
                    s = s.replace(&format!("{{{k}}}"), &value_text(v));
                }
                s
            };
            // Matrix keys name the instances and fill `{key}` in table names; a key that is
            // also a parameter of the kind sets that parameter.
            let mut params = d.params.clone();
            for (k, v) in &combo {
                if known.contains(&k.as_str()) {
                    params.insert(k.clone(), v.clone());
                }
            }
            let name = if combo.is_empty() {
                d.name.clone()
            } else {
                let tags: Vec<String> = combo
                    .iter()
                    .map(|(k, v)| format!("{k}={}", value_text(v)))
                    .collect();
                format!("{}[{}]", d.name, tags.join(","))
            };
            let writes: Vec<String> = d.writes.iter().map(|w| subst(w)).collect();
            if !combo.is_empty()
                && writes.iter().any(|w| d.writes.contains(w))
                && d.matrix.values().any(|v| v.len() > 1)
            {
                return Err(at(
                    "a matrix stage must put its matrix keys, e.g. {index}, in every table it writes".into(),
                ));
            }
            instances.push(Instance {
                name,
                stage: d.name.clone(),
                kind: d.kind.clone(),
                params,
                uses: d.uses.iter().map(|u| subst(u)).collect(),
                writes,
                line,
            });
        }
    }
    // `uses` patterns with one '*' stand for every written table that matches, in order.
    let written: Vec<String> = instances.iter().flat_map(|i| i.writes.iter().cloned()).collect();
    for inst in instances.iter_mut() {
        let mut uses = Vec::new();
        for u in &inst.uses {
            match u.split_once('*') {
                Some((pre, post)) => {
                    let m: Vec<String> = written
                        .iter()
                        .filter(|w| {
                            w.len() >= pre.len() + post.len() && w.starts_with(pre) && w.ends_with(post)
                        })
                        .cloned()
                        .collect();
                    if m.is_empty() {
                        return Err(format!(
                            "{origin}:{}: stage '{}': no table matches '{u}'",
                            inst.line, inst.name
                        ));
                    }
                    uses.extend(m);
                }
                None => uses.push(u.clone()),
            }
        }
        inst.uses = uses;
    }
    // Writers.
    let mut writer: BTreeMap<&str, &Instance> = BTreeMap::new();
    for inst in &instances {
        for t in &inst.writes {
            if let Some(other) = writer.insert(t, inst) {
                return Err(format!(
                    "{origin}:{}: table '{t}' is written by both '{}' (line {}) and '{}'",
                    inst.line, other.name, other.line, inst.name
                ));
            }
        }
    }
    for inst in &instances {
        for t in &inst.uses {
            if !writer.contains_key(t.as_str()) {
                let hint = stages::did_you_mean(t, writer.keys().copied())
                    .map(|s| format!(" (did you mean '{s}'?)"))
                    .unwrap_or_default();
                return Err(format!(
                    "{origin}:{}: stage '{}' uses table '{t}', which no stage writes{hint}",
                    inst.line, inst.name
                ));
            }
        }
    }
    // Topological order (Kahn), file order among ready instances.
    let n = instances.len();
    let index_of: BTreeMap<&str, usize> = instances
        .iter()
        .enumerate()
        .map(|(i, x)| (x.name.as_str(), i))
        .collect();
    let deps: Vec<BTreeSet<usize>> = instances
        .iter()
        .map(|inst| {
            inst.uses
                .iter()
                .map(|t| index_of[writer[t.as_str()].name.as_str()])
                .collect()
        })
        .collect();
    let mut done = vec![false; n];
    let mut order = Vec::with_capacity(n);
    while order.len() < n {
        let next = (0..n).find(|&i| !done[i] && deps[i].iter().all(|&d| done[d]));
        match next {
            Some(i) => {
                done[i] = true;
                order.push(i);
            }
            None => {
                let stuck: Vec<String> = (0..n)
                    .filter(|&i| !done[i])
                    .map(|i| format!("'{}' (line {})", instances[i].name, instances[i].line))
                    .collect();
                return Err(format!("{origin}: the stages form a cycle: {}", stuck.join(", ")));
            }
        }
    }
    Ok(order.into_iter().map(|i| instances[i].clone()).collect())
}

#[cfg(test)]
mod tests {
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

    #[test]
    fn expands_matrices_and_orders_by_dependency() {
        let p = parse(OK, "t.toml").unwrap();
        let inst = expand_and_check(&p, "t.toml").unwrap();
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
        assert_eq!(inst[4].writes, vec!["selection_O1", "history_O1"]);
        assert_eq!(inst[4].params["index"].as_str(), Some("O1"));
    }

    #[test]
    fn rejects_bad_pipelines_naming_the_line() {
        let bad_kind = OK.replace("kind = \"split\"", "kind = \"splt\"");
        let e = expand_and_check(&parse(&bad_kind, "t.toml").unwrap(), "t.toml").unwrap_err();
        assert!(
            e.contains("t.toml:17") && e.contains("did you mean 'split'"),
            "{e}"
        );
        let bad_param = OK.replace("matrix = { index", "params = { seeed = 3 }\nmatrix = { index");
        let e = expand_and_check(&parse(&bad_param, "t.toml").unwrap(), "t.toml").unwrap_err();
        assert!(
            e.contains("unknown parameter 'seeed'") && e.contains("did you mean 'seed'"),
            "{e}"
        );
        let dup = OK.replace(
            "writes = [\"poses\", \"pq\"]",
            "writes = [\"poses\", \"quarantine\"]",
        );
        let e = expand_and_check(&parse(&dup, "t.toml").unwrap(), "t.toml").unwrap_err();
        assert!(e.contains("'quarantine' is written by both"), "{e}");
        let unknown = OK.replace("uses = [\"measured\"]", "uses = [\"measurd\"]");
        let e = expand_and_check(&parse(&unknown, "t.toml").unwrap(), "t.toml").unwrap_err();
        assert!(
            e.contains("which no stage writes") && e.contains("did you mean 'measured'"),
            "{e}"
        );
        let cycle = OK.replace("uses = [\"joints\", \"tracker\"]", "uses = [\"joints\", \"ver\"]");
        let e = expand_and_check(&parse(&cycle, "t.toml").unwrap(), "t.toml").unwrap_err();
        assert!(e.contains("cycle"), "{e}");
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
        let e = apply_overrides(&mut p, &["spilt.verify=1".into()]).unwrap_err();
        assert!(e.contains("did you mean 'split'"), "{e}");
    }
}
