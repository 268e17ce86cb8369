//! Text that came from a file or an FMU, made safe to print: bounded and printable.

use std::path::Path;

/// Most characters of untrusted text shown in one message.
pub const MAX_CHARS: usize = 200;

/// Most characters of a whole message that quotes untrusted text (several quotes of it).
pub const MAX_MESSAGE_CHARS: usize = 1000;

/// `text` with non-printable characters escaped and at most [`MAX_CHARS`] characters kept
/// (an ellipsis and the original length mark a cut).
pub fn cap(text: &str) -> String {
    cap_to(text, MAX_CHARS)
}

/// [`cap`] with a limit of `max` characters.
pub fn cap_to(text: &str, max: usize) -> String {
    let mut out = String::new();
    for (shown, c) in text.chars().enumerate() {
        if shown == max {
            out.push_str(&format!("... ({} characters in all)", text.chars().count()));
            return out;
        }
        if c.is_control() && c != ' ' {
            out.extend(c.escape_default());
        } else {
            out.push(c);
        }
    }
    out
}

/// A path from the user or a file, for a message.
pub fn path(path: &Path) -> String {
    cap(&path.to_string_lossy())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn long_and_raw_text_is_cut_and_escaped() {
        assert_eq!(cap("a\u{1b}[31m\n"), "a\\u{1b}[31m\\n");
        let long = "x".repeat(5000);
        let shown = cap(&long);
        assert!(
            shown.len() < 260 && shown.ends_with("(5000 characters in all)"),
            "{shown}"
        );
        assert_eq!(cap("plain"), "plain");
    }
}
