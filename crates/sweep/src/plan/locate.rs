//! Where a key is written in plan text, and which key a place in it writes:
//! the text parsed once more with the spans of its keys and values (toml's
//! `DeTable`), so that an error names the line of the value itself — the
//! third value of `grid.sigma`, the second `[[grid.strain]]`, a key inside
//! the fourth `[[points]]` — however the tables are written.

use std::ops::Range;

use toml::Spanned;
use toml::de::{DeTable, DeValue};

/// Plan text and, where it parses, its keys' and values' spans.
pub(super) struct Source<'t> {
    text: &'t str,
    doc: Option<DeTable<'t>>,
}

/// Where one key is written: the key's own span and its value's (an array
/// element's is the element's, an `[[array]]` table's its header).
struct Found {
    key: Range<usize>,
    value: Range<usize>,
}

impl<'t> Source<'t> {
    pub(super) fn new(text: &'t str) -> Self {
        let doc = DeTable::parse(text).ok().map(Spanned::into_inner);
        Self { text, doc }
    }

    /// The 1-based line holding byte `offset`.
    pub(super) fn line_at(&self, offset: usize) -> usize {
        self.text[..offset.min(self.text.len())]
            .matches('\n')
            .count()
            + 1
    }

    /// The line of `key` as [`super::PlanError`] names keys: dotted tables,
    /// array elements by index (`grid.sigma[2]`, `points[1].strain.eps`,
    /// `grid.strain[0]`); an element's line is the element's own, a key's the
    /// key's. None where the key is not written (a default).
    pub(super) fn line(&self, key: &str) -> Option<usize> {
        let found = self.find(key)?;
        let indexed = key.ends_with(']');
        Some(self.line_at(if indexed { found.value } else { found.key }.start))
    }

    /// The value of `key` as the plan writes it (`0.10`, `{ mode = "none" }`),
    /// where it is written inline.
    pub(super) fn written(&self, key: &str) -> Option<&'t str> {
        let found = self.find(key)?;
        let text = self.text.get(found.value)?.trim();
        // An `[[array]]` table's span is its header, not its value.
        (!text.starts_with("[[")).then_some(text)
    }

    fn find(&self, key: &str) -> Option<Found> {
        let mut table = self.doc.as_ref()?;
        let mut segments = key.split('.').peekable();
        while let Some(segment) = segments.next() {
            let (name, index) = match segment.split_once('[') {
                Some((name, rest)) => (name, Some(rest.strip_suffix(']')?.parse::<usize>().ok()?)),
                None => (segment, None),
            };
            let (k, mut value) = table.get_key_value(name)?;
            if let Some(i) = index {
                value = value.get_ref().as_array()?.get(i)?;
            }
            if segments.peek().is_none() {
                return Some(Found {
                    key: if index.is_some() {
                        value.span()
                    } else {
                        k.span()
                    },
                    value: value.span(),
                });
            }
            table = value.get_ref().as_table()?;
        }
        None
    }

    /// The dotted key whose key or value holds byte `offset` (the deepest
    /// one), to name the key of a value TOML or serde rejects.
    pub(super) fn key_at(&self, offset: usize) -> Option<String> {
        fn search(table: &DeTable<'_>, prefix: &str, offset: usize) -> Option<String> {
            for (k, v) in table.iter() {
                let name = if prefix.is_empty() {
                    k.get_ref().to_string()
                } else {
                    format!("{prefix}.{}", k.get_ref())
                };
                let inside = |r: Range<usize>| r.contains(&offset);
                match v.get_ref() {
                    DeValue::Table(t) => {
                        if let Some(deeper) = search(t, &name, offset) {
                            return Some(deeper);
                        }
                    }
                    DeValue::Array(a) => {
                        for (i, e) in a.iter().enumerate() {
                            let element = format!("{name}[{i}]");
                            if let Some(t) = e.get_ref().as_table()
                                && let Some(deeper) = search(t, &element, offset)
                            {
                                return Some(deeper);
                            }
                            if inside(e.span()) {
                                return Some(element);
                            }
                        }
                    }
                    _ => {}
                }
                if inside(k.span()) || inside(v.span()) {
                    return Some(name);
                }
            }
            None
        }
        search(self.doc.as_ref()?, "", offset)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = r#"version = 2
name = "x"
[scene]
rows = 4
strain = { mode = "uniaxial-x", eps = 0.2 }
[grid]
sigma = [
  0.0,
  0.10,
  -1e-1,
]
[[grid.strain]]
mode = "none"
[[grid.strain]]
mode = "isotropic"
eps = 0.1
[[points]]
sigma = 0.2
[[points]]
level = 1
[points.strain]
mode = "none"
"#;

    #[test]
    fn keys_are_found_on_their_own_lines() {
        let s = Source::new(TEXT);
        let line = |k: &str| s.line(k);
        assert_eq!(line("name"), Some(2));
        assert_eq!(line("scene.rows"), Some(4));
        assert_eq!(line("scene.strain"), Some(5));
        assert_eq!(line("scene.strain.eps"), Some(5));
        assert_eq!(line("grid.sigma"), Some(7));
        assert_eq!(line("grid.sigma[0]"), Some(8));
        assert_eq!(line("grid.sigma[2]"), Some(10));
        assert_eq!(line("grid.strain[0]"), Some(12));
        assert_eq!(line("grid.strain[1]"), Some(14));
        assert_eq!(line("grid.strain[1].eps"), Some(16));
        assert_eq!(line("points[0]"), Some(17));
        assert_eq!(line("points[1]"), Some(19));
        assert_eq!(line("points[1].strain.mode"), Some(22));
        // Not written, or beyond the array: no line.
        assert_eq!(line("scene.t_end"), None);
        assert_eq!(line("grid.sigma[3]"), None);
        assert_eq!(line("points[2]"), None);
    }

    #[test]
    fn values_read_as_written() {
        let s = Source::new(TEXT);
        assert_eq!(s.written("grid.sigma[1]"), Some("0.10"));
        assert_eq!(s.written("grid.sigma[2]"), Some("-1e-1"));
        assert_eq!(
            s.written("scene.strain"),
            Some(r#"{ mode = "uniaxial-x", eps = 0.2 }"#)
        );
        assert_eq!(s.written("grid.strain[0]"), None);
    }

    #[test]
    fn a_place_names_its_key() {
        let s = Source::new(TEXT);
        let at = |needle: &str| s.key_at(TEXT.find(needle).unwrap());
        assert_eq!(at("rows").as_deref(), Some("scene.rows"));
        assert_eq!(at("-1e-1").as_deref(), Some("grid.sigma[2]"));
        assert_eq!(at("eps = 0.1").as_deref(), Some("grid.strain[1].eps"));
        assert_eq!(at("level").as_deref(), Some("points[1].level"));
        assert_eq!(
            at("mode = \"none\"").as_deref(),
            Some("grid.strain[0].mode")
        );
        // Text that does not parse has no keys.
        assert_eq!(Source::new("[scene\nrows = 4").key_at(8), None);
    }
}
