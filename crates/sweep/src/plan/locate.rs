//! Where a key is written in plan text, and which key a line writes.

/// The line of `key` (dotted: `scene.dt`, `grid.sigma`) in plan text, found by
/// its table header and its `name =` line.
/// The dotted key that line `line` (1-based) of a plan sets, if it sets one:
/// the inverse of [`find_key`], to name the key of a value TOML rejects.
pub(super) fn key_at(text: &str, line: usize) -> Option<String> {
    let mut tables = Tables::default();
    for l in text.lines().take(line - 1) {
        tables.header(l.trim());
    }
    let (name, _) = text.lines().nth(line - 1)?.split_once('=')?;
    let name = name.trim();
    if name.is_empty() || name.starts_with('[') {
        return None;
    }
    Some(if tables.current.is_empty() {
        name.to_string()
    } else {
        format!("{}.{name}", tables.current)
    })
}

/// The table a plan's lines are in, as [`PlanError`] names keys: `scene`,
/// `grid`, the `j`-th `[[points]]` as `points[j]` (and its sub-tables).
#[derive(Default)]
struct Tables {
    current: String,
    points: usize,
}

impl Tables {
    /// Follows a header line; whether `l` was one.
    fn header(&mut self, l: &str) -> bool {
        if l == "[[points]]" {
            self.current = format!("points[{}]", self.points);
            self.points += 1;
            return true;
        }
        let Some(h) = l.strip_prefix('[').and_then(|h| h.strip_suffix(']')) else {
            return false;
        };
        let h = h.trim();
        self.current = match h.strip_prefix("points.") {
            Some(sub) if self.points > 0 => format!("points[{}].{sub}", self.points - 1),
            _ => h.to_string(),
        };
        true
    }
}

pub(super) fn find_key(text: &str, key: &str) -> Option<usize> {
    let (table, name) = match key.rsplit_once('.') {
        Some((t, n)) => (t, n),
        None => ("", key),
    };
    let mut tables = Tables::default();
    for (i, line) in text.lines().enumerate() {
        let l = line.trim();
        if tables.header(l) {
            // A whole listed point (`points[j]`) is found at its header.
            if tables.current == key {
                return Some(i + 1);
            }
            continue;
        }
        if tables.current == table && l.split('=').next().is_some_and(|k| k.trim() == name) {
            return Some(i + 1);
        }
    }
    None
}
