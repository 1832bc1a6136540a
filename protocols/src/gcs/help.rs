//! The `HLP?` and `HPA?` lists.
//!
//! Their exact layout on a C-867 is not documented where we looked. What is believed (from other
//! GCS 2.0 boxes): `HLP?` is a header line, one line per command (`MOV Set Target Position`)
//! and a footer; `HPA?` one line per parameter, `0xID=` followed by tab-separated fields
//! (command level, item count, data type, group, description). The parsers are tolerant: they
//! keep the lines that have the shape of an entry and skip the rest (headers, footers). The
//! encoders write that believed layout with the header `The following commands are valid:` /
//! `The following parameters are valid:` and the footer `end of help`.

/// One line of `HLP?`: a command mnemonic and its description.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct HelpEntry {
    /// The mnemonic, e.g. `MOV` or `*IDN?` or `#24`.
    pub command: String,
    /// The rest of the line, e.g. `Set Target Position`.
    pub description: String,
}

/// One line of `HPA?`: a parameter id and the rest of its line.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ParameterHelp {
    /// The parameter id, e.g. 0x9.
    pub id: u32,
    /// Everything after `0xID=`, with a leading tab removed (tab-separated fields).
    pub description: String,
}

/// Header line of the `HLP?` answer the encoder writes.
pub const HLP_HEADER: &str = "The following commands are valid:";
/// Header line of the `HPA?` answer the encoder writes.
pub const HPA_HEADER: &str = "The following parameters are valid:";
/// Last line of the `HLP?`/`HPA?` answers the encoder writes.
pub const HELP_FOOTER: &str = "end of help";

/// True if `token` has the shape of a GCS mnemonic: `[A-Z*#][A-Z0-9?*#]*`.
pub fn is_mnemonic(token: &str) -> bool {
    let mut chars = token.chars();
    matches!(chars.next(), Some('A'..='Z' | '*' | '#'))
        && chars.all(|c| matches!(c, 'A'..='Z' | '0'..='9' | '?' | '*' | '#'))
}
