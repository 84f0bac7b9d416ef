//! The crate's one error type. Every fallible public function returns [`CoreError`]; the wasm layer
//! turns it into a JS `Error` whose message is [`CoreError`]'s `Display`.

use thiserror::Error;

/// Everything that can go wrong in the core, each variant saying what and where.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum CoreError {
    /// A configuration value is missing, malformed or out of its bounds. `field` is the JSON path
    /// (e.g. `tissue.epidermis_stiffness` or `muscles[3].insertion`).
    #[error("invalid config at `{field}`: {reason}")]
    InvalidConfig {
        /// JSON path of the offending field.
        field: String,
        /// What is wrong with it.
        reason: String,
    },
    /// The simulation produced a non-finite value or a node left the face (> 10 cm from rest); the state
    /// was rolled back to the start of the frame.
    #[error("simulation became non-finite or exploded at frame {frame}, substep {step} (state rolled back to the start of the frame)")]
    NonFinite {
        /// Data frame index (0-based) being simulated.
        frame: u64,
        /// Substep within the frame (0-based).
        step: u32,
    },
    /// A per-call argument is wrong (length, range, NaN).
    #[error("invalid argument `{name}`: {reason}")]
    InvalidArgument {
        /// Argument name.
        name: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A stimulus link cannot be made or read: the message says what is wrong and where (as the page
    /// shows it).
    #[error("{0}")]
    Link(String),
    /// A snapshot or other binary blob could not be decoded.
    #[error("could not decode {what}: {reason}")]
    Decode {
        /// What was being decoded.
        what: String,
        /// Why it failed.
        reason: String,
    },
}

impl CoreError {
    /// Shorthand for [`CoreError::InvalidConfig`].
    pub fn config(field: impl Into<String>, reason: impl Into<String>) -> Self {
        CoreError::InvalidConfig { field: field.into(), reason: reason.into() }
    }
    /// Shorthand for [`CoreError::InvalidArgument`].
    pub fn arg(name: impl Into<String>, reason: impl Into<String>) -> Self {
        CoreError::InvalidArgument { name: name.into(), reason: reason.into() }
    }
}

/// Result alias used throughout the crate.
pub type Result<T> = std::result::Result<T, CoreError>;

/// Deserializes `T` from JSON text; an error names the JSON path where it occurred (`tissue.node_mass_kg`,
/// `muscles[0]`; `.` at the root), found from the parser's line and column by [`json_path_at`].
/// Written instead of `serde_path_to_error`: its tracking wrappers, instantiated for every type they
/// visit (the model config is a deep tree), cost the wasm module tens of KB.
pub fn from_json_path<T: serde::de::DeserializeOwned>(text: &str) -> std::result::Result<T, (String, String)> {
    serde_json::from_str::<T>(text).map_err(|e| {
        let path = if e.line() > 0 { json_path_at(text, e.line(), e.column()) } else { ".".to_string() };
        (path, e.to_string())
    })
}

/// The JSON path of the value being read at `line` / `column` (1-based, as `serde_json` reports them):
/// the keys and indices of the containers open there and the key (or index) last begun.
pub(crate) fn json_path_at(text: &str, line: usize, column: usize) -> String {
    enum Frame {
        Object(Option<String>, bool),
        Array(usize),
    }
    // the byte offset of (line, column)
    let mut end = text.len();
    let (mut l, mut c) = (1, 0);
    for (i, ch) in text.char_indices() {
        if l == line && c >= column {
            end = i;
            break;
        }
        if ch == '\n' {
            l += 1;
            c = 0;
        } else {
            c += 1;
        }
    }
    let mut stack: Vec<Frame> = Vec::new();
    let bytes = text.as_bytes();
    let mut i = 0;
    while i < end {
        match bytes[i] {
            b'{' => stack.push(Frame::Object(None, true)),
            b'[' => stack.push(Frame::Array(0)),
            b'}' | b']' => {
                stack.pop();
            }
            b',' => match stack.last_mut() {
                Some(Frame::Object(k, want_key)) => {
                    *k = None;
                    *want_key = true;
                }
                Some(Frame::Array(n)) => *n += 1,
                None => {}
            },
            b':' => {
                if let Some(Frame::Object(_, want_key)) = stack.last_mut() {
                    *want_key = false;
                }
            }
            b'"' => {
                // a string: a key where one is wanted, else a value
                let start = i + 1;
                i += 1;
                while i < bytes.len() && bytes[i] != b'"' {
                    i += if bytes[i] == b'\\' { 2 } else { 1 };
                }
                if let Some(Frame::Object(k, true)) = stack.last_mut() {
                    *k = Some(text.get(start..i.min(text.len())).unwrap_or("").to_string());
                }
            }
            _ => {}
        }
        i += 1;
    }
    let mut path = String::new();
    for f in &stack {
        match f {
            Frame::Object(Some(k), _) => {
                if !path.is_empty() {
                    path.push('.');
                }
                path.push_str(k);
            }
            Frame::Object(None, _) => {}
            Frame::Array(n) => path.push_str(&format!("[{n}]")),
        }
    }
    if path.is_empty() {
        ".".to_string()
    } else {
        path
    }
}

/// Deserializes an options object from JSON; an unknown or malformed field is refused as
/// `<prefix>.<path>` ([`from_json_path`]).
pub(crate) fn from_json_fields<T: serde::de::DeserializeOwned>(text: &str, prefix: &str) -> Result<T> {
    from_json_path(text).map_err(|(path, why)| {
        CoreError::arg(if path == "." { prefix.to_string() } else { format!("{prefix}.{path}") }, why)
    })
}

#[cfg(test)]
mod tests {
    use super::json_path_at;

    #[test]
    fn the_path_at_a_position_names_the_keys_and_indices_open_there() {
        let t = r#"{"version":1,"tissue":{"a":1,"node_mass_kg":null},"muscles":[{"x":1},{"name":"X","f":"s"}]}"#;
        let at = |needle: &str| json_path_at(t, 1, t.find(needle).unwrap() + needle.len());
        assert_eq!(at("null"), "tissue.node_mass_kg");
        assert_eq!(at(r#""f":"s""#), "muscles[1].f");
        assert_eq!(at(r#"{"x":1}"#), "muscles[0]");
        assert_eq!(at(r#"{"version""#), "version");
        assert_eq!(json_path_at("{\n \"a\": {\n  \"b\": [1, 2, \"q\"]\n }\n}", 3, 17), "a.b[2]");
    }
}
