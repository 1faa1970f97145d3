//! Field paths into a scenario's TOML table (`plant.initial_state_deg[0]`): parsed, and
//! values set at them, so that a sweep never builds a scenario but edits its file's table.

/// One step of a field path: a table key or an array index.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Seg {
    Key(String),
    Index(usize),
}

/// `a.b[2].c` → [a, b, 2, c].
pub fn parse_path(field: &str) -> std::result::Result<Vec<Seg>, String> {
    let bad = || {
        format!("field '{field}': not a dotted path (give e.g. \"plant.stiffness_scale\", \"controller\" or \"reference[0].amplitude_deg\")")
    };
    let mut out = Vec::new();
    for part in field.split('.') {
        let (key, mut rest) = match part.find('[') {
            Some(i) => (&part[..i], &part[i..]),
            None => (part, ""),
        };
        if key.is_empty()
            || !key
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        {
            return Err(bad());
        }
        out.push(Seg::Key(key.to_string()));
        while !rest.is_empty() {
            let close = rest.find(']').ok_or_else(bad)?;
            if !rest.starts_with('[') {
                return Err(bad());
            }
            let i: usize = rest[1..close].parse().map_err(|_| bad())?;
            out.push(Seg::Index(i));
            rest = &rest[close + 1..];
        }
    }
    Ok(out)
}

/// Sets `v` at `path` in `table`: missing tables on the way are created, arrays are indexed
/// (the index must exist), the last step is replaced.
pub fn set_path(
    table: &mut toml::Table,
    path: &[Seg],
    v: toml::Value,
) -> std::result::Result<(), String> {
    let Some((Seg::Key(first), rest)) = path.split_first() else {
        return Err("a field path starts with a key".into());
    };
    if rest.is_empty() {
        table.insert(first.clone(), v);
        return Ok(());
    }
    let next = step_into(table, first, first, rest)?;
    set_in(next, first, rest, v)
}

/// The value at key `k` of `t` on the way to `rest` (`name`: the path up to and with `k`): a
/// missing key becomes an empty table, except before an index, which needs the base's array.
fn step_into<'a>(
    t: &'a mut toml::Table,
    k: &str,
    name: &str,
    rest: &[Seg],
) -> std::result::Result<&'a mut toml::Value, String> {
    if let (false, Some(Seg::Index(i))) = (t.contains_key(k), rest.first()) {
        return Err(format!(
            "{name}[{i}]: the base scenario has no {name}, so it has no entry {i} to set; give the whole array instead (field = \"{name}\", values = [[…], …])"
        ));
    }
    Ok(t.entry(k.to_string())
        .or_insert_with(|| toml::Value::Table(toml::Table::new())))
}

fn set_in(
    node: &mut toml::Value,
    at: &str,
    path: &[Seg],
    v: toml::Value,
) -> std::result::Result<(), String> {
    let (seg, rest) = path
        .split_first()
        .expect("set_in is called with a non-empty path");
    let child = match (seg, node) {
        (Seg::Key(k), toml::Value::Table(t)) => {
            if rest.is_empty() {
                t.insert(k.clone(), v);
                return Ok(());
            }
            step_into(t, k, &format!("{at}.{k}"), rest)?
        }
        (Seg::Index(i), toml::Value::Array(a)) => {
            let n = a.len();
            let slot = a.get_mut(*i).ok_or_else(|| {
                format!("{at}[{i}]: the base scenario's {at} has {n} entries (indices 0..{n})")
            })?;
            if rest.is_empty() {
                *slot = v;
                return Ok(());
            }
            slot
        }
        (Seg::Key(k), other) => {
            return Err(format!(
                "{at}.{k}: the base scenario's {at} is a {}, not a table{}",
                other.type_str(),
                if other.is_array() {
                    &"; index it, e.g. [0]" as &str
                } else {
                    ""
                }
            ))
        }
        (Seg::Index(i), other) => {
            return Err(format!(
                "{at}[{i}]: the base scenario's {at} is a {}, not an array",
                other.type_str()
            ))
        }
    };
    let here = match seg {
        Seg::Key(k) => format!("{at}.{k}"),
        Seg::Index(i) => format!("{at}[{i}]"),
    };
    set_in(child, &here, rest, v)
}

/// Merges `over` into `base`: tables merge key by key, any other value replaces.
pub fn merge_table(base: &mut toml::Table, over: &toml::Table) {
    for (k, v) in over {
        match (base.get_mut(k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge_table(b, o),
            _ => {
                base.insert(k.clone(), v.clone());
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(t: &str) -> toml::Table {
        toml::from_str(t).unwrap()
    }

    /// Paths set values in nested tables (creating missing ones) and array entries; a path
    /// through a scalar or past an array's end is refused with the path in the message.
    #[test]
    fn set_path_in_tables_and_arrays() {
        let mut t = table("[plant]\ninitial_state_deg = [1.0, 2.0]\n[[reference]]\nx = 1\n");
        let p = |f: &str| parse_path(f).unwrap();
        set_path(&mut t, &p("plant.disturbance.amplitude"), 0.5.into()).unwrap();
        set_path(&mut t, &p("plant.initial_state_deg[1]"), 3.0.into()).unwrap();
        set_path(&mut t, &p("reference[0].x"), 2.into()).unwrap();
        let want = table(
            "[plant]\ninitial_state_deg = [1.0, 3.0]\n[plant.disturbance]\namplitude = 0.5\n[[reference]]\nx = 2\n",
        );
        assert_eq!(t, want);
        let e = set_path(&mut t, &p("plant.initial_state_deg[2]"), 0.into()).unwrap_err();
        assert!(
            e.contains("plant.initial_state_deg[2]") && e.contains("2 entries"),
            "{e}"
        );
        let e = set_path(&mut t, &p("reference.x"), 0.into()).unwrap_err();
        assert!(e.contains("reference.x") && e.contains("array"), "{e}");
        // An entry of an array the base does not have: say so, and how to set the whole array
        // (not that an empty table is "not an array").
        for f in ["plant.payload_deg[0]", "disturbances[1]"] {
            let e = set_path(&mut t, &p(f), 0.into()).unwrap_err();
            assert!(
                e.contains("has no") && e.contains("whole array"),
                "{f}: {e}"
            );
        }
        assert_eq!(t, want, "a refused path changes nothing");
        assert!(parse_path("a..b").is_err() && parse_path("a[x]").is_err());
    }
}
