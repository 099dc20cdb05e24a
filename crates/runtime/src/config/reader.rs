//! The one reader of every table of the file: [`Section`] hands out a table's values by key
//! and collects every problem as a [`ConfigIssue`] named by its full dotted key from the
//! file's root (`camera.fx`, `motors.left.pwm_pin`).
//!
//! A section's reader asks for each of its keys once, in the order they are documented; a
//! value of the wrong type is a problem and leaves the setting at its default; when the
//! section is done, every key nobody asked for is an unknown key, listed with the known ones
//! (the keys asked for). A table's unknown keys come first among its problems, then the
//! problems of its values in the order they were asked for.

use std::fmt::Display;
use std::str::FromStr;

use follower_core::ConfigIssue;
use serde::de::DeserializeOwned;

/// One table of the file being read (the root, `[camera]`, `[motors.left]`).
pub(super) struct Section<'i> {
    /// Dotted key of the table from the root; empty for the root.
    path: String,
    /// The keys not yet asked for.
    table: toml::Table,
    /// The keys asked for, in order.
    asked: Vec<&'static str>,
    /// Every problem of the file.
    issues: &'i mut Vec<ConfigIssue>,
    /// Where this table's problems begin in `issues`.
    start: usize,
}

impl<'i> Section<'i> {
    /// The file's top level.
    pub(super) fn root(table: toml::Table, issues: &'i mut Vec<ConfigIssue>) -> Self {
        Self {
            path: String::new(),
            table,
            asked: Vec::new(),
            start: issues.len(),
            issues,
        }
    }

    /// The full key of `key` in this table.
    fn full_key(&self, key: &str) -> String {
        if self.path.is_empty() {
            key.to_owned()
        } else {
            format!("{}.{key}", self.path)
        }
    }

    /// Records a problem with `key` of this table.
    pub(super) fn issue(&mut self, key: &str, problem: impl Into<String>) {
        let key = self.full_key(key);
        self.issues.push(ConfigIssue::new(key, problem));
    }

    /// Records the problems a crate's own rules found, whose keys are already full
    /// (`detector.tile_size`); a key this table already reported is not reported twice.
    pub(super) fn push(&mut self, found: impl IntoIterator<Item = ConfigIssue>) {
        for issue in found {
            if !self.issues[self.start..].iter().any(|i| i.key == issue.key) {
                self.issues.push(issue);
            }
        }
    }

    /// The value of `key` if present and of type `T` (numbers, booleans, strings, arrays,
    /// and the names of serde enums); a value of another type is a problem.
    pub(super) fn value<T: DeserializeOwned>(&mut self, key: &'static str) -> Option<T> {
        self.asked.push(key);
        let value = self.table.remove(key)?;
        match T::deserialize(value) {
            Ok(v) => Some(v),
            Err(e) => {
                self.issue(key, e.message());
                None
            }
        }
    }

    /// Puts the value of `key`, if present and of the slot's type, into `slot`.
    pub(super) fn set<T: DeserializeOwned>(&mut self, key: &'static str, slot: &mut T) {
        if let Some(v) = self.value(key) {
            *slot = v;
        }
    }

    /// The value of `key` if present, of type `T` and accepted by `ok`; a rejected value is
    /// the problem `why(value)`.
    pub(super) fn checked<T: DeserializeOwned + Copy>(
        &mut self,
        key: &'static str,
        ok: impl Fn(T) -> bool,
        why: impl Fn(T) -> String,
    ) -> Option<T> {
        let v = self.value(key)?;
        if ok(v) {
            Some(v)
        } else {
            self.issue(key, why(v));
            None
        }
    }

    /// The string of `key` parsed as one of `T`'s names (the detector's choices); a name
    /// that is none of them is the parser's problem.
    pub(super) fn named<T>(&mut self, key: &'static str) -> Option<T>
    where
        T: FromStr,
        T::Err: Display,
    {
        let name: String = self.value(key)?;
        match name.parse() {
            Ok(v) => Some(v),
            Err(e) => {
                self.issue(key, e.to_string());
                None
            }
        }
    }

    /// Reads the table under `key` with `read` and checks it for unknown keys; `None` when
    /// it is absent, or not a table (a problem).
    pub(super) fn table<T>(
        &mut self,
        key: &'static str,
        read: impl FnOnce(&mut Section<'_>) -> T,
    ) -> Option<T> {
        self.asked.push(key);
        let path = self.full_key(key);
        match self.table.remove(key)? {
            toml::Value::Table(table) => {
                let mut section = Section {
                    path,
                    table,
                    asked: Vec::new(),
                    start: self.issues.len(),
                    issues: &mut *self.issues,
                };
                let v = read(&mut section);
                section.finish();
                Some(v)
            }
            other => {
                let problem = format!("must be a table ([{path}]), got {}", other.type_str());
                self.issues.push(ConfigIssue::new(path, problem));
                None
            }
        }
    }

    /// Reports the keys nobody asked for (sections, at the root), ahead of the table's other
    /// problems.
    pub(super) fn finish(self) {
        let what = if self.path.is_empty() {
            "section"
        } else {
            "key"
        };
        let known = self.asked.join(", ");
        let unknown: Vec<ConfigIssue> = self
            .table
            .keys()
            .map(|key| {
                ConfigIssue::new(
                    self.full_key(key),
                    format!("unknown {what} (expected one of: {known})"),
                )
            })
            .collect();
        self.issues.splice(self.start..self.start, unknown);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read(text: &str, f: impl FnOnce(&mut Section<'_>)) -> Vec<String> {
        let mut issues = Vec::new();
        let mut root = Section::root(toml::from_str(text).unwrap(), &mut issues);
        f(&mut root);
        root.finish();
        issues.iter().map(ToString::to_string).collect()
    }

    #[test]
    fn values_types_and_unknown_keys_are_named_by_their_full_keys() {
        let mut got = (None, None, None);
        let issues = read(
            "[a]\nx = 2\ny = \"wide\"\nz = 3\n[a.b]\nw = 1.5\nv = 0\n",
            |root| {
                root.table("a", |a| {
                    got.0 = a.value::<f64>("x");
                    got.1 = a.value::<f64>("y");
                    a.table("b", |b| {
                        got.2 = b.checked("w", |w: f64| w < 1.0, |w| format!("{w}"))
                    });
                });
            },
        );
        // An integer is a number; the rejected and wrong-typed values are left out.
        assert_eq!(got, (Some(2.0), None, None));
        assert_eq!(
            issues,
            [
                "a.z: unknown key (expected one of: x, y, b)",
                "a.y: invalid type: string \"wide\", expected f64",
                "a.b.v: unknown key (expected one of: w)",
                "a.b.w: 1.5",
            ]
        );
    }

    #[test]
    fn non_tables_unknown_sections_and_repeated_keys() {
        let issues = read("a = 3\nc = 1\n", |root| {
            assert!(root.table("a", |_| ()).is_none());
            assert!(root.table("b", |_| ()).is_none());
            root.push([ConfigIssue::new("a", "again"), ConfigIssue::new("b.x", "p")]);
        });
        assert_eq!(
            issues,
            [
                "c: unknown section (expected one of: a, b)",
                "a: must be a table ([a]), got integer",
                "b.x: p",
            ]
        );
    }
}
