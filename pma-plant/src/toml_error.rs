//! One-line TOML error messages that name the entry (issue 7).
//!
//! The `toml` crate reports a syntax or type error with a byte span and a
//! multi-line source excerpt. The loaders (track, vehicle, controller
//! parameters) want `file: entry: rule` on one line, where the entry is the
//! dotted path of the offending key (`stops[1].position_m`,
//! `units[0].engine.idle_speed_radps`) and the rule is the parser's message
//! with the line and column. [`describe`] derives the path from the text
//! before the span: the last table header (`[a.b]`, `[[a]]` counted per
//! array) and the key on the error's line.

use std::path::Path;

/// An error of a loader that names the file, the entry and the rule
/// (`TrainConfig`'s and `Track`'s loaders share [`parse`] and [`read_file`]).
pub trait SourceError: Sized {
    /// The error for `entry` of the file or embedded source `source_name`.
    fn at(source_name: &str, entry: String, rule: String) -> Self;
}

/// Deserialises `text` (unknown fields are errors where the type says so);
/// a syntax or type error names `source`, the entry and the rule.
///
/// # Errors
/// The first TOML syntax or type error, described by [`describe`].
pub fn parse<T: serde::de::DeserializeOwned, E: SourceError>(
    text: &str,
    source: &str,
) -> Result<T, E> {
    toml::from_str(text).map_err(|e| {
        let (entry, rule) = describe(text, &e);
        E::at(source, entry, rule)
    })
}

/// Reads a UTF-8 text file; returns its text and its name for messages.
///
/// # Errors
/// The file cannot be read (missing, not UTF-8, …), entry `file`.
pub fn read_file<E: SourceError>(path: &Path) -> Result<(String, String), E> {
    let name = path.display().to_string();
    match std::fs::read_to_string(path) {
        Ok(text) => Ok((text, name)),
        Err(e) => Err(E::at(&name, "file".into(), format!("cannot be read: {e}"))),
    }
}

/// `(entry, rule)` for a TOML error in `text`: the dotted path of the entry
/// at the error (or `(file)` when none applies) and the parser's message with
/// its line and column, all on one line.
pub fn describe(text: &str, err: &toml::de::Error) -> (String, String) {
    let msg = err.message().trim().replace('\n', " ");
    let Some(span) = err.span() else {
        return ("(file)".to_string(), msg);
    };
    let start = span.start.min(text.len());
    let before = text.get(..start).unwrap_or("");
    let line_no = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    let mut header = String::new();
    let mut arrays: Vec<(String, usize)> = Vec::new();
    let mut entry: Option<String> = None;
    for (k, raw) in text.lines().enumerate() {
        if k + 1 > line_no {
            break;
        }
        let line = raw.trim();
        let at_error = k + 1 == line_no;
        let name_ok = |h: &str| {
            !h.trim().is_empty()
                && h.chars()
                    .all(|c| c.is_ascii_alphanumeric() || "_-. \"".contains(c))
        };
        if let Some(h) = line
            .strip_prefix("[[")
            .and_then(|l| l.split("]]").next())
            .filter(|h| name_ok(h))
        {
            let name = h.trim().to_string();
            match arrays.iter_mut().find(|(n, _)| *n == name) {
                Some((_, i)) => *i += 1,
                None => arrays.push((name.clone(), 0)),
            }
            header = resolve(&name, &arrays);
            if at_error {
                entry = Some(header.clone());
            }
        } else if let Some(h) = line
            .strip_prefix('[')
            .and_then(|l| l.split(']').next())
            .filter(|h| name_ok(h))
        {
            header = resolve(h.trim(), &arrays);
            if at_error {
                entry = Some(header.clone());
            }
        } else if at_error {
            if let Some((key, _)) = line.split_once('=') {
                let key = key.trim().trim_matches('"');
                if !key.is_empty() {
                    entry = Some(join(&header, key));
                }
            }
        }
    }
    let mut entry = entry.unwrap_or_else(|| header.clone());
    if let Some(field) = msg
        .strip_prefix("missing field `")
        .and_then(|r| r.split('`').next())
    {
        entry = join(&entry, field);
    }
    if entry.is_empty() {
        entry = "(file)".to_string();
    }
    (entry, format!("{msg} (line {line_no}, column {col})"))
}

fn join(header: &str, key: &str) -> String {
    if header.is_empty() {
        key.to_string()
    } else {
        format!("{header}.{key}")
    }
}

/// `a.b.c` with every prefix that is an array of tables given its index.
fn resolve(dotted: &str, arrays: &[(String, usize)]) -> String {
    let mut out = String::new();
    let mut prefix = String::new();
    for part in dotted.split('.').map(str::trim) {
        if !prefix.is_empty() {
            prefix.push('.');
        }
        prefix.push_str(part);
        if !out.is_empty() {
            out.push('.');
        }
        out.push_str(part);
        if let Some((_, i)) = arrays.iter().find(|(n, _)| *n == prefix) {
            out.push_str(&format!("[{i}]"));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Stop {
        position_m: f64,
        dwell_s: f64,
    }
    #[derive(Debug, serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct File {
        name: String,
        stops: Vec<Stop>,
    }

    fn err(text: &str) -> (String, String) {
        match toml::from_str::<File>(text) {
            Ok(f) => panic!("accepted {f:?}"),
            Err(e) => describe(text, &e),
        }
    }

    #[test]
    fn entries_are_named() {
        let ok = "name = \"x\"\n[[stops]]\nposition_m = 0.0\ndwell_s = 1.0\n";
        let (e, r) = err(&format!(
            "{ok}[[stops]]\nposition_m = \"far\"\ndwell_s = 1.0\n"
        ));
        assert_eq!(e, "stops[1].position_m");
        assert!(r.contains("line 6") && r.contains("invalid type"), "{r}");
        let (e, r) = err(&format!("{ok}[[stops]]\nposition_m = 1.0\n"));
        assert_eq!(e, "stops[1].dwell_s", "{r}");
        let (e, _) = err(&format!("{ok}[[stops]]\nposition_m = 1.0\ndwel_s = 1.0\n"));
        assert_eq!(e, "stops[1].dwel_s");
        let (e, r) = err("");
        assert_eq!(e, "name", "{r}");
        let (_, r) = err("name = = 1");
        assert!(r.contains("line 1") && !r.contains('\n'), "{r}");
        let (e, _) = err("name = \"x\"\n[[[\n");
        assert_eq!(e, "(file)");
    }
}
