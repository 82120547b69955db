//! One pass over the bytes of a file, before any parsing: how many arrays,
//! objects and keys it holds and how deeply it nests. Strings are skipped with
//! the JSON string grammar (a backslash escapes the next byte), so the count
//! is exact for valid JSON; for invalid JSON it may be off, and the parser
//! refuses the file anyway. No allocation, linear time.

/// What [`scan`] counted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Scan {
    /// `[`, `{` and `:` outside strings.
    pub structures: usize,
    /// The deepest nesting of `[` and `{` outside strings.
    pub depth: usize,
}

/// Count the structures and the nesting depth of `bytes`.
pub fn scan(bytes: &[u8]) -> Scan {
    let (mut n, mut depth, mut deepest) = (0usize, 0usize, 0usize);
    let (mut in_str, mut esc) = (false, false);
    for &b in bytes {
        if in_str {
            if esc {
                esc = false;
            } else if b == b'\\' {
                esc = true;
            } else if b == b'"' {
                in_str = false;
            }
            continue;
        }
        match b {
            b'"' => in_str = true,
            b'[' | b'{' => {
                n += 1;
                depth += 1;
                deepest = deepest.max(depth);
            }
            b']' | b'}' => depth = depth.saturating_sub(1),
            b':' => n += 1,
            _ => {}
        }
    }
    Scan {
        structures: n,
        depth: deepest,
    }
}
