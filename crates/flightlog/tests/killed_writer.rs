//! A writer killed mid-recording (SIGKILL: no `finish`, no summary, no footer) leaves one of two
//! files: cut right after a flushed chunk, or cut inside the chunk it had opened since. Both
//! read back everything flushed, with a warning, never as an error.

use crate::common;

use std::cell::RefCell;
use std::io::{Cursor, Seek, SeekFrom, Write};
use std::rc::Rc;

use common::*;
use rotorfdi_flightlog::{Compression, LogWriter, WriterOptions, read_mcap};

/// A file the test can look at while the writer still holds it, as the disk would show it
/// to a reader after the process died.
#[derive(Clone, Default)]
struct SharedFile(Rc<RefCell<Cursor<Vec<u8>>>>);

impl SharedFile {
    fn snapshot(&self) -> Vec<u8> {
        self.0.borrow().get_ref().clone()
    }
}

impl Write for SharedFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.0.borrow_mut().write(buf)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

impl Seek for SharedFile {
    fn seek(&mut self, pos: SeekFrom) -> std::io::Result<u64> {
        self.0.borrow_mut().seek(pos)
    }
}

fn writer(file: &SharedFile, compression: Compression) -> LogWriter<SharedFile> {
    let options = WriterOptions {
        compression,
        ..WriterOptions::default()
    };
    LogWriter::new(file.clone(), options).unwrap()
}

#[test]
fn a_writer_killed_after_a_flush_or_inside_the_next_chunk_leaves_a_file_that_reads() {
    for compression in [Compression::Zstd, Compression::Lz4, Compression::None] {
        let file = SharedFile::default();
        let mut log = writer(&file, compression);
        for i in 0..5 {
            log.attitude(&attitude(i)).unwrap();
        }
        log.flush().unwrap();
        let after_flush = file.snapshot();
        for i in 5..8 {
            log.attitude(&attitude(i)).unwrap();
        }
        let inside_next_chunk = file.snapshot();
        assert!(
            inside_next_chunk.len() > after_flush.len(),
            "{compression:?}"
        );

        for (name, bytes) in [
            ("after the flush", &after_flush),
            ("in the next chunk", &inside_next_chunk),
        ] {
            let read =
                read_mcap(bytes).unwrap_or_else(|e| panic!("{compression:?}, killed {name}: {e}"));
            assert_eq!(read.attitude.len(), 5, "{compression:?}, killed {name}");
            assert_eq!(read.attitude[4], attitude(4));
            assert!(
                read.warnings
                    .iter()
                    .any(|w| w.contains("truncated") || w.contains("unfinished")),
                "{compression:?}, killed {name}: {:?}",
                read.warnings
            );
        }
        drop(log);
    }
}
