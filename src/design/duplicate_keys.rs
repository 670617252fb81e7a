//! Duplicate object keys in design JSON. `serde_json::Value` keeps the last of repeated keys
//! silently; docs/DESIGN.md §3 wants typos and copy-paste slips to fail, so a second scan over the
//! (already well-formed) text finds the first repeated key and names its JSON path.

/// Path of the first repeated key, e.g. `membrane.material.young`, or None. `text` must be
/// well-formed JSON (serde_json accepted it): the scanner trusts its structure.
pub fn first_duplicate(text: &str) -> Option<String> {
    enum Frame {
        Object { path: String, keys: Vec<String> },
        Array { path: String, index: usize },
    }
    // Path of the value that starts at the current position.
    fn child_path(stack: &[Frame], pending_key: &Option<String>) -> String {
        match stack.last() {
            None => String::new(),
            Some(Frame::Object { path, .. }) => {
                let k = pending_key.as_deref().unwrap_or("");
                if path.is_empty() {
                    k.to_string()
                } else {
                    format!("{path}.{k}")
                }
            }
            Some(Frame::Array { path, index }) => format!("{path}[{index}]"),
        }
    }
    let b = text.as_bytes();
    let mut stack: Vec<Frame> = Vec::new();
    let mut pending_key: Option<String> = None;
    let mut i = 0;
    while i < b.len() {
        match b[i] {
            b'{' | b'[' => {
                let path = child_path(&stack, &pending_key);
                pending_key = None;
                stack.push(if b[i] == b'{' {
                    Frame::Object {
                        path,
                        keys: Vec::new(),
                    }
                } else {
                    Frame::Array { path, index: 0 }
                });
                i += 1;
            }
            b'}' | b']' => {
                stack.pop();
                i += 1;
            }
            b',' => {
                if let Some(Frame::Array { index, .. }) = stack.last_mut() {
                    *index += 1;
                }
                pending_key = None;
                i += 1;
            }
            b'"' => {
                let start = i;
                i += 1;
                while i < b.len() && b[i] != b'"' {
                    i += if b[i] == b'\\' { 2 } else { 1 };
                }
                i += 1;
                // A string is a key when it sits in an object and no key is pending.
                if let Some(Frame::Object { path, keys }) = stack.last_mut() {
                    if pending_key.is_none() {
                        let raw = &text[start..i.min(text.len())];
                        let key: String = serde_json::from_str(raw).unwrap_or_default();
                        if keys.contains(&key) {
                            return Some(if path.is_empty() {
                                key
                            } else {
                                format!("{path}.{key}")
                            });
                        }
                        keys.push(key.clone());
                        pending_key = Some(key);
                    }
                }
            }
            _ => i += 1,
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::first_duplicate;

    #[test]
    fn finds_repeated_keys_with_their_path() {
        assert_eq!(first_duplicate(r#"{"a": 1, "b": 2}"#), None);
        assert_eq!(first_duplicate(r#"{"a": 1, "a": 2}"#).as_deref(), Some("a"));
        assert_eq!(
            first_duplicate(r#"{"m": {"x": {"y": 1, "y": 2}}}"#).as_deref(),
            Some("m.x.y")
        );
        assert_eq!(
            first_duplicate(r#"{"r": [{"p": 1}, {"p": 2, "c": true, "p": 3}]}"#).as_deref(),
            Some("r[1].p")
        );
        // Same key in sibling objects, string values that look like keys, escapes.
        assert_eq!(
            first_duplicate(r#"{"r": [{"p": "p"}, {"p": "a\"b"}], "s": {"p": 1}}"#),
            None
        );
        // Escaped spelling of the same key is the same key.
        assert_eq!(
            first_duplicate(r#"{"ab": 1, "a\u0062": 2}"#).as_deref(),
            Some("ab")
        );
        assert_eq!(
            first_duplicate(r#"[[1, 2], {"k": [], "k": {}}]"#).as_deref(),
            Some("[1].k")
        );
    }
}
