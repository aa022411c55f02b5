//! Typed reading of a parsed scene file: every value knows its JSON path, so an error can
//! name the file, the path and the offending value, and say what was expected. Every member
//! read is recorded, so that what the loader never read can be named afterwards
//! ([`ReadKeys::unread`]): a key quintet does not know is said, never dropped in silence.

use std::cell::RefCell;
use std::collections::HashSet;
use std::path::Path;

use glam::DVec3;

use super::json::Value;

/// A value in a scene file, with where it came from.
#[derive(Clone, Copy)]
pub struct Node<'a> {
    pub value: &'a Value,
    path: &'a PathSegment<'a>,
    pub file: &'a Path,
    read: &'a ReadKeys,
}

/// The object members of one document that were read, by address.
#[derive(Default)]
pub struct ReadKeys(RefCell<HashSet<*const Value>>);

impl ReadKeys {
    fn mark(&self, value: &Value) {
        self.0.borrow_mut().insert(value as *const Value);
    }

    /// The JSON paths of the members of `root` (at any depth) that were never read; the
    /// members of an unread object are not listed again.
    pub fn unread(&self, root: &Value) -> Vec<String> {
        let mut out = Vec::new();
        self.collect_unread(root, &PathSegment::Root, &mut out);
        out
    }

    fn collect_unread(&self, value: &Value, path: &PathSegment<'_>, out: &mut Vec<String>) {
        match value {
            Value::Object(members) => {
                for (key, member) in members {
                    let segment = PathSegment::Key(path, key);
                    if self.0.borrow().contains(&(member as *const Value)) {
                        self.collect_unread(member, &segment, out);
                    } else {
                        let mut text = String::new();
                        segment.render(&mut text);
                        out.push(text);
                    }
                }
            }
            Value::Array(items) => {
                for (i, item) in items.iter().enumerate() {
                    self.collect_unread(item, &PathSegment::Index(path, i), out);
                }
            }
            _ => {}
        }
    }
}

/// A JSON path as a linked list of segments, so that descending costs no allocation.
pub enum PathSegment<'a> {
    Root,
    Key(&'a PathSegment<'a>, &'a str),
    Index(&'a PathSegment<'a>, usize),
}

impl PathSegment<'_> {
    fn render(&self, out: &mut String) {
        match self {
            PathSegment::Root => {}
            PathSegment::Key(parent, key) => {
                parent.render(out);
                if !out.is_empty() {
                    out.push('.');
                }
                out.push_str(key);
            }
            PathSegment::Index(parent, index) => {
                parent.render(out);
                out.push_str(&format!("[{index}]"));
            }
        }
    }
}

/// The error type of scene reading: a message that already names file, path and value.
pub type Error = anyhow::Error;

impl<'a> Node<'a> {
    /// The document root; the members read through it are recorded in `read`.
    pub fn root(value: &'a Value, file: &'a Path, read: &'a ReadKeys) -> Self {
        Node { value, path: &PathSegment::Root, file, read }
    }

    /// The JSON path of this value, e.g. `primitives[3].transform.rotation`.
    pub fn path(&self) -> String {
        let mut out = String::new();
        self.path.render(&mut out);
        if out.is_empty() {
            out.push_str("(top level)");
        }
        out
    }

    /// An error about this value: `FILE: PATH = VALUE: MESSAGE`.
    pub fn error(&self, message: impl std::fmt::Display) -> Error {
        anyhow::anyhow!("{}: `{}` = {}: {message}", self.file.display(), self.path(), self.value.preview())
    }

    /// An error about the member `key` of this object: `FILE: PATH.KEY = VALUE: MESSAGE`.
    pub fn error_at(&self, key: &str, message: impl std::fmt::Display) -> Error {
        match self.with(key, |member| Err::<(), _>(member.error(&message))) {
            Err(error) => error,
            Ok(_) => self.missing(key, &message.to_string()),
        }
    }

    /// An error about a member of this object that is missing.
    pub fn missing(&self, key: &str, what: &str) -> Error {
        anyhow::anyhow!("{}: `{}` has no `{key}`: {what}", self.file.display(), self.path())
    }

    /// Calls `f` with the member `key` of this object, if present.
    pub fn with<T>(&self, key: &str, f: impl FnOnce(Node<'_>) -> Result<T, Error>) -> Result<Option<T>, Error> {
        let Value::Object(members) = self.value else {
            return Err(self.error("expected an object"));
        };
        match members.iter().find(|(k, _)| k == key) {
            None => Ok(None),
            Some((k, value)) => {
                self.read.mark(value);
                let segment = PathSegment::Key(self.path, k);
                f(Node { value, path: &segment, file: self.file, read: self.read }).map(Some)
            }
        }
    }

    /// Whether this object has the member `key`.
    pub fn has(&self, key: &str) -> bool {
        matches!(self.value, Value::Object(m) if m.iter().any(|(k, _)| k == key))
    }

    /// The keys of this object in file order (empty for non-objects).
    pub fn keys(&self) -> Vec<&'a str> {
        match self.value {
            Value::Object(members) => members.iter().map(|(k, _)| k.as_str()).collect(),
            _ => Vec::new(),
        }
    }

    /// Calls `f` with each element of this array, collecting the results.
    pub fn each<T>(&self, mut f: impl FnMut(Node<'_>) -> Result<T, Error>) -> Result<Vec<T>, Error> {
        let Value::Array(items) = self.value else {
            return Err(self.error("expected an array"));
        };
        items
            .iter()
            .enumerate()
            .map(|(i, value)| {
                let segment = PathSegment::Index(self.path, i);
                f(Node { value, path: &segment, file: self.file, read: self.read })
            })
            .collect()
    }

    pub fn as_f64(&self) -> Result<f64, Error> {
        match self.value {
            Value::Number(n) => Ok(*n),
            _ => Err(self.error("expected a number")),
        }
    }

    /// A number that must be finite.
    pub fn as_finite(&self) -> Result<f64, Error> {
        let n = self.as_f64()?;
        if n.is_finite() {
            Ok(n)
        } else {
            Err(self.error("expected a finite number"))
        }
    }

    pub fn as_bool(&self) -> Result<bool, Error> {
        match self.value {
            Value::Bool(b) => Ok(*b),
            _ => Err(self.error("expected true or false")),
        }
    }

    pub fn as_str(&self) -> Result<&'a str, Error> {
        match self.value {
            Value::String(s) => Ok(s),
            _ => Err(self.error("expected a string")),
        }
    }

    /// A finite vector of `N` numbers; a single number stands for all `N` (as in Tungsten).
    pub fn as_vector<const N: usize>(&self) -> Result<[f64; N], Error> {
        match self.value {
            Value::Number(_) => Ok([self.as_finite()?; N]),
            Value::Array(items) if items.len() == N => {
                let numbers = self.each(|n| n.as_finite())?;
                Ok(numbers.try_into().expect("length checked"))
            }
            Value::Array(items) => Err(self.error(format!("expected {N} numbers, found {}", items.len()))),
            _ => Err(self.error(format!("expected a number or an array of {N} numbers"))),
        }
    }

    pub fn as_vec3(&self) -> Result<DVec3, Error> {
        self.as_vector::<3>().map(DVec3::from_array)
    }

    /// The member `key` read by `read`, or `default` when absent.
    pub fn get_or<T>(
        &self,
        key: &str,
        default: T,
        read: impl FnOnce(Node<'_>) -> Result<T, Error>,
    ) -> Result<T, Error> {
        Ok(self.with(key, read)?.unwrap_or(default))
    }

    pub fn f64_or(&self, key: &str, default: f64) -> Result<f64, Error> {
        self.get_or(key, default, |n| n.as_finite())
    }

    pub fn bool_or(&self, key: &str, default: bool) -> Result<bool, Error> {
        self.get_or(key, default, |n| n.as_bool())
    }

    pub fn vec3_or(&self, key: &str, default: DVec3) -> Result<DVec3, Error> {
        self.get_or(key, default, |n| n.as_vec3())
    }

    /// The string member `key`, required.
    pub fn str_required(&self, key: &str) -> Result<String, Error> {
        self.with(key, |n| n.as_str().map(str::to_owned))?.ok_or_else(|| self.missing(key, "it is required"))
    }
}

#[cfg(test)]
mod tests {
    use super::super::json::parse;
    use super::*;

    #[test]
    fn errors_name_file_path_and_value() {
        let value = parse(r#"{"primitives": [{"type": "quad"}, {"transform": {"scale": "big"}}]}"#).unwrap();
        let read = ReadKeys::default();
        let root = Node::root(&value, Path::new("scene.json"), &read);
        let err = root
            .with("primitives", |p| {
                p.each(|prim| prim.get_or("transform", (), |t| t.vec3_or("scale", DVec3::ONE).map(|_| ())))
            })
            .unwrap_err();
        let text = err.to_string();
        assert!(text.contains("scene.json"), "{text}");
        assert!(text.contains("primitives[1].transform.scale"), "{text}");
        assert!(text.contains("\"big\""), "{text}");
    }

    #[test]
    fn unread_members_are_named_by_path() {
        let value =
            parse(r#"{"camera": {"fov": 60, "tonemap": "filmic"}, "extra": {"a": 1}, "list": [{"x": 1, "y": 2}]}"#)
                .unwrap();
        let read = ReadKeys::default();
        let root = Node::root(&value, Path::new("s.json"), &read);
        root.with("camera", |c| c.f64_or("fov", 1.0)).unwrap();
        root.with("list", |l| l.each(|item| item.f64_or("x", 0.0))).unwrap();
        assert_eq!(read.unread(&value), ["camera.tonemap", "extra", "list[0].y"]);
    }

    #[test]
    fn scalar_stands_for_vector() {
        let value = parse(r#"{"a": 2.5, "b": [1, 2, 3], "c": [1, 2]}"#).unwrap();
        let read = ReadKeys::default();
        let root = Node::root(&value, Path::new("s.json"), &read);
        assert_eq!(root.vec3_or("a", DVec3::ZERO).unwrap(), DVec3::splat(2.5));
        assert_eq!(root.vec3_or("b", DVec3::ZERO).unwrap(), DVec3::new(1.0, 2.0, 3.0));
        assert!(root.vec3_or("c", DVec3::ZERO).unwrap_err().to_string().contains("expected 3 numbers, found 2"));
        assert_eq!(root.vec3_or("missing", DVec3::X).unwrap(), DVec3::X);
    }
}
