//! Text on the GCS line is 8-bit cp1252 (the `#7` answer bytes 0xB1/0xB0 are `±`/`°`).
//! These convert between it and Rust strings for the answers that carry free text.

/// cp1252 characters for the bytes 0x80..=0x9F. The five bytes cp1252 leaves undefined map to
/// the C1 control of the same value, as the WHATWG encoding standard does.
const HIGH: [char; 32] = [
    '€', '\u{81}', '‚', 'ƒ', '„', '…', '†', '‡', 'ˆ', '‰', 'Š', '‹', 'Œ', '\u{8d}', 'Ž', '\u{8f}',
    '\u{90}', '‘', '’', '“', '”', '•', '–', '—', '˜', '™', 'š', '›', 'œ', '\u{9d}', 'ž', 'Ÿ',
];

/// Decodes cp1252 bytes; every byte maps to a character, so this cannot fail.
pub fn decode_cp1252(bytes: &[u8]) -> String {
    bytes
        .iter()
        .map(|&b| match b {
            0x80..=0x9f => HIGH[usize::from(b - 0x80)],
            _ => char::from(b),
        })
        .collect()
}

/// The cp1252 byte for `ch`, if it has one.
pub fn encode_cp1252_char(ch: char) -> Option<u8> {
    match u32::from(ch) {
        c @ (0..=0x7f | 0xa0..=0xff) => Some(c as u8),
        _ => HIGH.iter().position(|&h| h == ch).map(|i| 0x80 + i as u8),
    }
}

/// Appends `text` as cp1252 to `out`; on a character cp1252 lacks, returns it and appends
/// nothing.
pub fn encode_cp1252(text: &str, out: &mut Vec<u8>) -> Result<(), char> {
    let start = out.len();
    for ch in text.chars() {
        match encode_cp1252_char(ch) {
            Some(b) => out.push(b),
            None => {
                out.truncate(start);
                return Err(ch);
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_byte_round_trips() {
        let all: Vec<u8> = (0..=255).collect();
        let text = decode_cp1252(&all);
        let mut back = Vec::new();
        encode_cp1252(&text, &mut back).unwrap();
        assert_eq!(back, all);
        assert_eq!(decode_cp1252(&[0xb1, 0xb0, 0x80]), "±°€");
        assert_eq!(encode_cp1252("日本", &mut back), Err('日'));
    }
}
