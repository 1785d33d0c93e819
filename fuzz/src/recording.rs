//! `recording_roundtrip`: what the recording reader makes of arbitrary text, written back with
//! the writer and read again, is the same records, bit for bit (NaN signs and `-0.0`
//! included), with no error; and writing those again gives the same text.

use gyrofuse_core::log::recording::{RecordingParser, write_header, write_record};
use gyrofuse_core::log::{DEFAULT_LINE_CAPACITY, LogError, Record, TextReader};

use crate::{check_text_reader, key};

/// The header and `records`, as the writer writes them.
pub fn write_all(records: &[Record]) -> String {
    let mut text = String::new();
    write_header(&mut text).expect("a String takes any text");
    for r in records {
        write_record(&mut text, r).expect("a String takes any text");
    }
    text
}

/// Records and errors of `text` read in one chunk with a reader of `L`-byte lines.
fn read<const L: usize>(text: &[u8]) -> (Vec<Record>, Vec<LogError>) {
    let mut reader = TextReader::<_, L>::new(RecordingParser::default());
    let (mut records, mut errors) = (Vec::new(), Vec::new());
    let mut sink = |r: Result<Record, LogError>| match r {
        Ok(r) => records.push(r),
        Err(e) => errors.push(e),
    };
    reader.feed(text, &mut sink);
    reader.finish(&mut sink);
    (records, errors)
}

/// The `recording_roundtrip` entry.
pub fn fuzz_recording_roundtrip(data: &[u8]) {
    check_text_reader(RecordingParser::default, data);
    let (records, _) = read::<{ crate::LINE }>(data);
    let text = write_all(&records);
    // Written lines may be longer than the input's (shortest round-trip floats of long
    // integers): read them back with the default buffer.
    let (back, errors) = read::<DEFAULT_LINE_CAPACITY>(text.as_bytes());
    assert!(errors.is_empty(), "the writer's text was refused: {errors:?}\n{text}");
    let (want, got): (Vec<_>, Vec<_>) =
        (records.iter().map(key).collect(), back.iter().map(key).collect());
    assert!(want == got, "write → read changed the records:\n{want:?}\n{got:?}\n{text}");
    assert_eq!(write_all(&back), text, "writing the records read back gives other text");
}
