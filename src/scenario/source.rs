//! Loading a scenario: the text, `--set` overrides applied by dotted path, deserialising, validating;
//! and turning an error found by path back into `file:line:column`.

use super::Scenario;
use crate::error::{Error, Result};

/// The scenario's text as loaded (after overrides), for locating errors by path.
#[derive(Clone, Debug)]
pub struct ScenarioSource {
    /// File name for messages.
    pub file: String,
    /// Final text (the file with `--set` overrides applied).
    pub text: String,
    /// Keys set on the command line (dotted paths), to attribute errors to them.
    pub overrides: Vec<String>,
    /// The `--set KEY=VALUE` arguments as given.
    pub settings: Vec<String>,
    /// The file's own text (before overrides): positions in messages are the file's lines.
    pub file_text: String,
}

/// An input error found by path before the location is known.
#[derive(Clone, Debug, PartialEq)]
pub struct PathError {
    /// Dotted path, `joints.0.kn`.
    pub path: String,
    /// What is wrong and what is allowed.
    pub message: String,
}

impl PathError {
    /// New error at `path`.
    pub fn new(path: impl Into<String>, message: impl Into<String>) -> Self {
        Self { path: path.into(), message: message.into() }
    }
}

impl ScenarioSource {
    /// Byte offset into the file's own text → `line:column` (1-based).
    fn line_col(&self, offset: usize) -> (usize, usize) {
        line_col(&self.file_text, offset)
    }

    /// The input error for a path: `file:line:column` of the deepest key of the path that exists, or
    /// `--set KEY` when an override set it.
    pub fn locate(&self, e: &PathError) -> Error {
        if let Some(k) = self.overrides.iter().find(|k| e.path == **k || e.path.starts_with(&format!("{k}."))) {
            return Error::Input { location: format!("--set {k}"), message: e.message.clone() };
        }
        let offset =
            toml_edit::ImDocument::parse(self.file_text.clone()).ok().and_then(|doc| span_of(doc.as_table(), &e.path));
        let location = match offset {
            Some(o) => {
                let (l, c) = self.line_col(o);
                format!("{}:{l}:{c}", self.file)
            }
            None => self.file.clone(),
        };
        Error::Input { location, message: e.message.clone() }
    }
}

fn span_of(root: &toml_edit::Table, path: &str) -> Option<usize> {
    use toml_edit::Item;
    let mut best: Option<usize> = None;
    let mut item: Option<&Item> = None;
    let mut table: Option<&toml_edit::Table> = Some(root);
    let mut inline: Option<&toml_edit::InlineTable> = None;
    let mut array: Option<&toml_edit::Array> = None;
    let mut aot: Option<&toml_edit::ArrayOfTables> = None;
    for part in path.split('.') {
        if let Ok(i) = part.parse::<usize>() {
            if let Some(a) = aot {
                let t = a.get(i)?;
                // A table of an array of tables has no span of its own: use its first key.
                if let Some(s) = t.iter().find_map(|(k, _)| t.key(k).and_then(|k| k.span())) {
                    best = Some(s.start);
                } else if let Some(s) = t.iter().find_map(|(_, v)| v.as_value().and_then(|v| v.span())) {
                    best = Some(s.start);
                }
                table = Some(t);
                inline = None;
                array = None;
                aot = None;
                continue;
            }
            if let Some(a) = array {
                let v = a.get(i)?;
                if let Some(s) = v.span() {
                    best = Some(s.start);
                }
                inline = v.as_inline_table();
                array = v.as_array();
                table = None;
                aot = None;
                continue;
            }
            return best;
        }
        let next: Option<&Item>;
        if let Some(t) = table {
            if let Some(s) = t.key(part).and_then(|k| k.span()) {
                best = Some(s.start);
            }
            next = t.get(part);
        } else if let Some(t) = inline {
            if let Some(s) = t.key(part).and_then(|k| k.span()) {
                best = Some(s.start);
            }
            match t.get(part) {
                Some(v) => {
                    inline = v.as_inline_table();
                    array = v.as_array();
                    table = None;
                    aot = None;
                    continue;
                }
                None => return best,
            }
        } else {
            return best;
        }
        item = next;
        let Some(it) = item else { return best };
        table = it.as_table();
        inline = it.as_inline_table();
        array = it.as_array();
        aot = it.as_array_of_tables();
    }
    let _ = item;
    best
}

/// Walks `parts` from the root (creating missing tables, indexing arrays of tables) and sets the value.
fn set_in_table_path(
    doc: &mut toml_edit::DocumentMut,
    parts: &[&str],
    value: toml_edit::Value,
    key: &str,
) -> std::result::Result<String, String> {
    fn walk(
        item: &mut toml_edit::Item,
        parts: &[&str],
        value: toml_edit::Value,
        key: &str,
    ) -> std::result::Result<(), String> {
        let Some((first, rest)) = parts.split_first() else {
            *item = toml_edit::Item::Value(value);
            return Ok(());
        };
        if let Ok(i) = first.parse::<usize>() {
            if let Some(a) = item.as_array_mut() {
                let len = a.len();
                let v = a.get_mut(i).ok_or_else(|| format!("'{key}': index {i} out of range (the array has {len})"))?;
                if rest.is_empty() {
                    *v = value;
                    return Ok(());
                }
                let t = v.as_inline_table_mut().ok_or_else(|| format!("'{key}': entry {i} is not a table"))?;
                return walk_inline(t, rest, value, key);
            }
            if rest.is_empty() {
                return Err(format!("'{key}': cannot replace a whole table of an array"));
            }
            if let Some(a) = item.as_array_of_tables_mut() {
                let len = a.len();
                let t = a.get_mut(i).ok_or_else(|| format!("'{key}': index {i} out of range (the array has {len})"))?;
                return walk_table(t, rest, value, key);
            }
            return Err(format!("'{key}': not an array before index {i}"));
        }
        if let Some(t) = item.as_table_mut() {
            return walk_table(t, parts, value, key);
        }
        if let Some(t) = item.as_inline_table_mut() {
            return walk_inline(t, parts, value, key);
        }
        Err(format!("'{key}': '{first}' is inside a value that is not a table"))
    }
    fn walk_table(
        t: &mut toml_edit::Table,
        parts: &[&str],
        value: toml_edit::Value,
        key: &str,
    ) -> std::result::Result<(), String> {
        let (first, rest) = parts.split_first().ok_or_else(|| format!("'{key}': empty path"))?;
        if rest.is_empty() {
            t.insert(first, toml_edit::Item::Value(value));
            return Ok(());
        }
        if !t.contains_key(first) {
            if rest[0].parse::<usize>().is_ok() {
                return Err(format!("'{key}': there is no array '{first}' to index"));
            }
            t.insert(first, toml_edit::Item::Table(toml_edit::Table::new()));
        }
        let next = t.get_mut(first).ok_or_else(|| format!("'{key}': cannot enter '{first}'"))?;
        walk(next, rest, value, key)
    }
    fn walk_inline(
        t: &mut toml_edit::InlineTable,
        parts: &[&str],
        value: toml_edit::Value,
        key: &str,
    ) -> std::result::Result<(), String> {
        let (first, rest) = parts.split_first().ok_or_else(|| format!("'{key}': empty path"))?;
        if rest.is_empty() {
            t.insert(*first, value);
            return Ok(());
        }
        if !t.contains_key(first) {
            if rest[0].parse::<usize>().is_ok() {
                return Err(format!("'{key}': there is no array '{first}' to index"));
            }
            t.insert(*first, toml_edit::Value::InlineTable(toml_edit::InlineTable::new()));
        }
        let next = t.get_mut(first).ok_or_else(|| format!("'{key}': cannot enter '{first}'"))?;
        if let Some(a) = next.as_array_mut() {
            let (idx, rest2) = rest.split_first().ok_or_else(|| format!("'{key}': empty path"))?;
            let i: usize = idx.parse().map_err(|_| format!("'{key}': '{first}' is an array; give an index"))?;
            let len = a.len();
            let v = a.get_mut(i).ok_or_else(|| format!("'{key}': index {i} out of range (the array has {len})"))?;
            if rest2.is_empty() {
                *v = value;
                return Ok(());
            }
            let it = v.as_inline_table_mut().ok_or_else(|| format!("'{key}': entry {i} is not a table"))?;
            return walk_inline(it, rest2, value, key);
        }
        let it = next.as_inline_table_mut().ok_or_else(|| format!("'{key}': '{first}' is not a table"))?;
        walk_inline(it, rest, value, key)
    }
    walk(doc.as_item_mut(), parts, value, key)?;
    Ok(key.to_string())
}

/// Reads a scenario file, applies overrides, deserialises and validates it.
pub fn load(path: &std::path::Path, overrides: &[String]) -> Result<(Scenario, ScenarioSource)> {
    let file = path.display().to_string();
    crate::error::ensure_regular(path)?;
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let text = String::from_utf8(bytes).map_err(|e| {
        let ok = e.utf8_error().valid_up_to();
        let bytes = e.as_bytes();
        let before = String::from_utf8_lossy(&bytes[..ok]);
        let line = before.matches('\n').count() + 1;
        let col = before.rsplit('\n').next().map(|l| l.chars().count()).unwrap_or(0) + 1;
        Error::Input {
            location: format!("{file}:{line}:{col}"),
            message: format!("byte 0x{:02x} is not UTF-8 text; scenario files are UTF-8", bytes[ok]),
        }
    })?;
    load_str(&file, &text, overrides)
}

/// As [`load`], from text.
pub fn load_str(file: &str, text: &str, overrides: &[String]) -> Result<(Scenario, ScenarioSource)> {
    let (final_text, keys) = apply_overrides(file, text, overrides)?;
    let source = ScenarioSource {
        file: file.to_string(),
        text: final_text,
        overrides: keys,
        settings: overrides.to_vec(),
        file_text: text.to_string(),
    };
    let scenario: Scenario = toml::from_str(&source.text).map_err(|e| deserialize_error(file, text, overrides, &e))?;
    scenario.validate().map_err(|e| source.locate(&e))?;
    Ok((scenario, source))
}

/// The text with the overrides applied (the text itself without any) and the keys they set.
fn apply_overrides(file: &str, text: &str, overrides: &[String]) -> Result<(String, Vec<String>)> {
    let mut doc: toml_edit::DocumentMut =
        text.parse().map_err(|e: toml_edit::TomlError| syntax_error(file, text, e.span(), e.message()))?;
    let mut keys = Vec::new();
    for kv in overrides {
        let (k, value) = kv.split_once('=').unwrap_or((kv.as_str(), ""));
        let parts: Vec<&str> = k.trim().split('.').collect();
        // VALUE is parsed as a TOML value (number, bool, array, quoted string), or else taken as a string.
        let value = value.trim();
        let parsed: toml_edit::Value = value.parse().unwrap_or_else(|_| toml_edit::Value::from(value));
        if !kv.contains('=') || parts.iter().any(|p| p.is_empty()) {
            return Err(Error::Input {
                location: format!("--set {}", shown(kv)),
                message: "expected KEY=VALUE with a dotted KEY such as joints.0.tension".into(),
            });
        }
        let key = set_in_table_path(&mut doc, &parts, parsed, k.trim())
            .map_err(|m| Error::Input { location: format!("--set {}", shown(kv)), message: m })?;
        keys.push(key);
    }
    Ok((if overrides.is_empty() { text.to_string() } else { doc.to_string() }, keys))
}

/// The input error of a scenario that parsed but did not deserialise. Without overrides, at the file's
/// line and column. With them, the final text is toml_edit's rewrite, whose lines are not the file's: the
/// overrides are applied one by one to the file's text, and the first after which the same error appears
/// is named (`--set KEY=VALUE`); when the file alone has it, the file's own position is given.
fn deserialize_error(file: &str, text: &str, overrides: &[String], e: &toml::de::Error) -> Error {
    let msg = e.message().to_string();
    let at_file = |err: &toml::de::Error| match err.span() {
        Some(span) => {
            let (l, c) = line_col(text, span.start);
            format!("{file}:{l}:{c}")
        }
        None => file.to_string(),
    };
    if overrides.is_empty() {
        return Error::Input { location: at_file(e), message: msg };
    }
    if let Err(base) = toml::from_str::<Scenario>(text) {
        if base.message() == msg {
            return Error::Input { location: at_file(&base), message: msg };
        }
    }
    for k in 1..=overrides.len() {
        let fails = match apply_overrides(file, text, &overrides[..k]) {
            Ok((t, _)) => toml::from_str::<Scenario>(&t).err().is_some_and(|err| err.message() == msg),
            Err(_) => false,
        };
        if fails {
            return Error::Input { location: format!("--set {}", shown(&overrides[k - 1])), message: msg };
        }
    }
    Error::Input {
        location: format!("--set {}", overrides.iter().map(|o| shown(o)).collect::<Vec<_>>().join(" ")),
        message: msg,
    }
}

/// Byte offset into `text` → `line:column` (1-based).
fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map(|l| l.chars().count()).unwrap_or(0) + 1;
    (line, col)
}

/// An override as the user typed it, control characters (a newline) escaped so that it stays on one line.
fn shown(kv: &str) -> String {
    kv.chars().map(|c| if c.is_control() { c.escape_default().to_string() } else { c.to_string() }).collect()
}

fn syntax_error(file: &str, text: &str, span: Option<std::ops::Range<usize>>, msg: &str) -> Error {
    let location = match span {
        Some(sp) => {
            let (l, c) = line_col(text, sp.start);
            format!("{file}:{l}:{c}")
        }
        None => file.to_string(),
    };
    Error::Input { location, message: msg.trim().to_string() }
}
