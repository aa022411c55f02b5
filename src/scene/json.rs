//! JSON as Tungsten reads it, and typed access that names the JSON path in every error.
//!
//! Tungsten parses its scene files with rapidjson's lenient flags, so real files carry
//! `//` and `/* */` comments, trailing commas and the literals `NaN`, `Inf`, `Infinity`
//! (optionally signed). `serde_json` rejects all of those, hence this small parser. Objects
//! keep their keys in file order so that everything built from them is deterministic.

use std::collections::HashMap;
use std::fmt;

/// A parsed JSON value. Numbers are `f64`, which may be NaN or infinite.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    Null,
    Bool(bool),
    Number(f64),
    String(String),
    Array(Vec<Value>),
    /// Keys in file order; a repeated key keeps its last value (as rapidjson lookups do not,
    /// but a well-formed scene never repeats one).
    Object(Vec<(String, Value)>),
}

impl Value {
    /// The name of this value's JSON type, for error messages.
    pub fn type_name(&self) -> &'static str {
        match self {
            Value::Null => "null",
            Value::Bool(_) => "a boolean",
            Value::Number(_) => "a number",
            Value::String(_) => "a string",
            Value::Array(_) => "an array",
            Value::Object(_) => "an object",
        }
    }

    /// A short rendering of the value for error messages (long values are cut).
    pub fn preview(&self) -> String {
        let text = match self {
            Value::Null => "null".to_string(),
            Value::Bool(b) => b.to_string(),
            Value::Number(n) => format_number(*n),
            Value::String(s) => format!("{s:?}"),
            Value::Array(items) => {
                let inner: Vec<String> = items.iter().map(Value::preview).collect();
                format!("[{}]", inner.join(", "))
            }
            Value::Object(_) => "{…}".to_string(),
        };
        if text.chars().count() > 60 {
            format!("{}…", text.chars().take(60).collect::<String>())
        } else {
            text
        }
    }
}

fn format_number(n: f64) -> String {
    if n.is_nan() {
        "NaN".into()
    } else if n.is_infinite() {
        if n > 0.0 { "Inf" } else { "-Inf" }.into()
    } else {
        n.to_string()
    }
}

/// A syntax error with its 1-based line and column.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SyntaxError {
    pub line: usize,
    pub column: usize,
    pub message: String,
}

impl fmt::Display for SyntaxError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "line {}, column {}: {}", self.line, self.column, self.message)
    }
}

impl std::error::Error for SyntaxError {}

/// Parses one JSON document the way Tungsten does (comments, trailing commas, NaN/Inf).
pub fn parse(text: &str) -> Result<Value, SyntaxError> {
    let mut parser = Parser { bytes: text.as_bytes(), pos: 0 };
    parser.skip_blank()?;
    let value = parser.value(0)?;
    parser.skip_blank()?;
    if parser.pos < parser.bytes.len() {
        return Err(parser.error("unexpected text after the end of the document"));
    }
    Ok(value)
}

/// Nesting deeper than this is rejected instead of overflowing the stack.
const MAX_DEPTH: usize = 512;

/// Objects with more keys than this find repeated keys through a hash map.
const INDEXED_KEYS: usize = 32;

struct Parser<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl Parser<'_> {
    fn error(&self, message: impl Into<String>) -> SyntaxError {
        let before = &self.bytes[..self.pos.min(self.bytes.len())];
        let line = before.iter().filter(|&&b| b == b'\n').count() + 1;
        let line_start = before.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
        let column = String::from_utf8_lossy(&before[line_start..]).chars().count() + 1;
        SyntaxError { line, column, message: message.into() }
    }

    fn peek(&self) -> Option<u8> {
        self.bytes.get(self.pos).copied()
    }

    /// Skips whitespace and comments.
    fn skip_blank(&mut self) -> Result<(), SyntaxError> {
        loop {
            match self.peek() {
                Some(b' ' | b'\t' | b'\n' | b'\r') => self.pos += 1,
                Some(b'/') if self.bytes.get(self.pos + 1) == Some(&b'/') => {
                    while !matches!(self.peek(), None | Some(b'\n')) {
                        self.pos += 1;
                    }
                }
                Some(b'/') if self.bytes.get(self.pos + 1) == Some(&b'*') => {
                    let start = self.pos;
                    self.pos += 2;
                    loop {
                        match self.peek() {
                            None => {
                                self.pos = start;
                                return Err(self.error("comment opened here is never closed"));
                            }
                            Some(b'*') if self.bytes.get(self.pos + 1) == Some(&b'/') => {
                                self.pos += 2;
                                break;
                            }
                            Some(_) => self.pos += 1,
                        }
                    }
                }
                _ => return Ok(()),
            }
        }
    }

    fn value(&mut self, depth: usize) -> Result<Value, SyntaxError> {
        if depth > MAX_DEPTH {
            return Err(self.error("nesting is too deep"));
        }
        match self.peek() {
            None => Err(self.error("unexpected end of the document, expected a value")),
            Some(b'{') => self.object(depth),
            Some(b'[') => self.array(depth),
            Some(b'"') => self.string().map(Value::String),
            Some(b't') => self.keyword("true", Value::Bool(true)),
            Some(b'f') => self.keyword("false", Value::Bool(false)),
            Some(b'n') => self.keyword("null", Value::Null),
            Some(b'-' | b'+' | b'0'..=b'9' | b'.' | b'N' | b'I') => self.number(),
            Some(_) => Err(self.error("expected a value (object, array, string, number, true, false or null)")),
        }
    }

    fn keyword(&mut self, word: &str, value: Value) -> Result<Value, SyntaxError> {
        if self.bytes[self.pos..].starts_with(word.as_bytes()) {
            self.pos += word.len();
            Ok(value)
        } else {
            Err(self.error(format!("expected `{word}`")))
        }
    }

    fn number(&mut self) -> Result<Value, SyntaxError> {
        let start = self.pos;
        let mut sign = 1.0;
        if let Some(c @ (b'-' | b'+')) = self.peek() {
            sign = if c == b'-' { -1.0 } else { 1.0 };
            self.pos += 1;
        }
        let rest = &self.bytes[self.pos..];
        for (word, value) in [("NaN", f64::NAN), ("Infinity", f64::INFINITY), ("Inf", f64::INFINITY)] {
            if rest.starts_with(word.as_bytes()) {
                self.pos += word.len();
                return Ok(Value::Number(sign * value));
            }
        }
        while let Some(b'0'..=b'9' | b'.' | b'e' | b'E' | b'-' | b'+') = self.peek() {
            self.pos += 1;
        }
        let text = std::str::from_utf8(&self.bytes[start..self.pos]).unwrap_or("");
        text.parse::<f64>().map(Value::Number).map_err(|_| {
            self.pos = start;
            self.error(format!("`{text}` is not a number"))
        })
    }

    fn string(&mut self) -> Result<String, SyntaxError> {
        let start = self.pos;
        self.pos += 1; // opening quote
        let mut out = Vec::new();
        loop {
            match self.peek() {
                None => {
                    self.pos = start;
                    return Err(self.error("string opened here is never closed"));
                }
                Some(b'"') => {
                    self.pos += 1;
                    break;
                }
                Some(b'\\') => {
                    self.pos += 1;
                    let escaped = match self.peek() {
                        Some(b'"') => '"',
                        Some(b'\\') => '\\',
                        Some(b'/') => '/',
                        Some(b'b') => '\u{8}',
                        Some(b'f') => '\u{c}',
                        Some(b'n') => '\n',
                        Some(b'r') => '\r',
                        Some(b't') => '\t',
                        Some(b'u') => {
                            self.pos += 1;
                            let c = self.unicode_escape()?;
                            let mut buf = [0u8; 4];
                            out.extend_from_slice(c.encode_utf8(&mut buf).as_bytes());
                            continue;
                        }
                        _ => return Err(self.error("unknown escape sequence in string")),
                    };
                    self.pos += 1;
                    out.push(escaped as u8);
                }
                Some(b) => {
                    out.push(b);
                    self.pos += 1;
                }
            }
        }
        String::from_utf8(out).map_err(|_| self.error("string is not valid UTF-8"))
    }

    /// Reads the hex digits after `\u`, joining surrogate pairs.
    fn unicode_escape(&mut self) -> Result<char, SyntaxError> {
        let first = self.hex4()?;
        let code = if (0xD800..0xDC00).contains(&first) {
            if !self.bytes[self.pos..].starts_with(b"\\u") {
                return Err(self.error("unpaired surrogate in \\u escape"));
            }
            self.pos += 2;
            let second = self.hex4()?;
            0x10000 + ((first - 0xD800) << 10) + (second.wrapping_sub(0xDC00) & 0x3FF)
        } else {
            first
        };
        char::from_u32(code).ok_or_else(|| self.error("invalid \\u escape"))
    }

    fn hex4(&mut self) -> Result<u32, SyntaxError> {
        let digits = self.bytes.get(self.pos..self.pos + 4).ok_or_else(|| self.error("short \\u escape"))?;
        let text = std::str::from_utf8(digits).map_err(|_| self.error("invalid \\u escape"))?;
        let code = u32::from_str_radix(text, 16).map_err(|_| self.error("invalid \\u escape"))?;
        self.pos += 4;
        Ok(code)
    }

    fn array(&mut self, depth: usize) -> Result<Value, SyntaxError> {
        self.pos += 1;
        let mut items = Vec::new();
        loop {
            self.skip_blank()?;
            if self.peek() == Some(b']') {
                self.pos += 1;
                return Ok(Value::Array(items));
            }
            items.push(self.value(depth + 1)?);
            self.skip_blank()?;
            match self.peek() {
                Some(b',') => self.pos += 1,
                Some(b']') => {}
                _ => return Err(self.error("expected `,` or `]` in array")),
            }
        }
    }

    fn object(&mut self, depth: usize) -> Result<Value, SyntaxError> {
        self.pos += 1;
        let mut members: Vec<(String, Value)> = Vec::new();
        // Where each key is, once there are enough keys that a linear search for repeats
        // would make a large object quadratic.
        let mut index: HashMap<String, usize> = HashMap::new();
        loop {
            self.skip_blank()?;
            match self.peek() {
                Some(b'}') => {
                    self.pos += 1;
                    return Ok(Value::Object(members));
                }
                Some(b'"') => {}
                _ => return Err(self.error("expected a quoted key or `}` in object")),
            }
            let key = self.string()?;
            self.skip_blank()?;
            if self.peek() != Some(b':') {
                return Err(self.error(format!("expected `:` after key {key:?}")));
            }
            self.pos += 1;
            self.skip_blank()?;
            let value = self.value(depth + 1)?;
            if members.len() == INDEXED_KEYS && index.is_empty() {
                index.extend(members.iter().enumerate().map(|(i, (k, _))| (k.clone(), i)));
            }
            let existing =
                if index.is_empty() { members.iter().position(|(k, _)| *k == key) } else { index.get(&key).copied() };
            match existing {
                Some(i) => members[i].1 = value,
                None => {
                    if !index.is_empty() {
                        index.insert(key.clone(), members.len());
                    }
                    members.push((key, value));
                }
            }
            self.skip_blank()?;
            match self.peek() {
                Some(b',') => self.pos += 1,
                Some(b'}') => {}
                _ => return Err(self.error("expected `,` or `}` in object")),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_what_tungsten_reads() {
        let text = r#"
        // a line comment
        {
            "a": [1, 2, 3,], /* block
            comment */
            "b": NaN, "c": -Inf, "d": Infinity, "e": +1.5e2,
            "s": "q\"\u00e9\n",
        }"#;
        let value = parse(text).unwrap();
        let Value::Object(members) = value else { panic!("not an object") };
        let get = |k: &str| members.iter().find(|(key, _)| key == k).unwrap().1.clone();
        assert_eq!(get("a"), Value::Array(vec![Value::Number(1.0), Value::Number(2.0), Value::Number(3.0)]));
        assert!(matches!(get("b"), Value::Number(n) if n.is_nan()));
        assert_eq!(get("c"), Value::Number(f64::NEG_INFINITY));
        assert_eq!(get("d"), Value::Number(f64::INFINITY));
        assert_eq!(get("e"), Value::Number(150.0));
        assert_eq!(get("s"), Value::String("q\"é\n".into()));
    }

    #[test]
    fn keeps_key_order() {
        let Value::Object(members) = parse(r#"{"z": 1, "a": 2, "m": 3}"#).unwrap() else { panic!() };
        let keys: Vec<&str> = members.iter().map(|(k, _)| k.as_str()).collect();
        assert_eq!(keys, ["z", "a", "m"]);
    }

    /// Found by review while writing `tests/fuzz_readers.rs`: repeated keys were looked up
    /// linearly, so an object of n keys took n²/2 comparisons (this 3.6 MB object: 74 s).
    /// The text is `{"k0": 0, "k1": 1, …, "k7": -1, "k199999": -2}`.
    #[test]
    fn large_objects_parse_in_linear_time() {
        let n = 200_000;
        let mut text: String = (0..n).map(|i| format!("\"k{i}\": {i},")).collect();
        text = format!("{{{text} \"k7\": -1, \"k{}\": -2}}", n - 1);
        let start = std::time::Instant::now();
        let Value::Object(members) = parse(&text).unwrap() else { panic!() };
        assert!(start.elapsed().as_secs_f64() < 5.0, "{:?}", start.elapsed());
        assert_eq!(members.len(), n);
        assert_eq!(members[7], ("k7".to_string(), Value::Number(-1.0)), "a repeated key keeps its last value");
        assert_eq!(members[n - 1].1, Value::Number(-2.0));
        assert_eq!(members[8].1, Value::Number(8.0));
    }

    #[test]
    fn syntax_errors_name_line_and_column() {
        let err = parse("{\n  \"a\": 1\n  \"b\": 2\n}").unwrap_err();
        assert_eq!((err.line, err.column), (3, 3), "{err}");
        assert!(err.message.contains("expected `,`"));
        assert!(parse("[1, 2").is_err());
        assert!(parse("{\"a\": tru}").is_err());
        assert!(parse("/* open").unwrap_err().message.contains("never closed"));
        assert!(parse("\"open").unwrap_err().message.contains("never closed"));
        assert!(parse("1 2").unwrap_err().message.contains("after the end"));
        assert!(parse(&"[".repeat(10_000)).unwrap_err().message.contains("too deep"));
    }
}
