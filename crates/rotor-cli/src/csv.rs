//! CSV numbers, in the form of [`rotor_sim::Num`]: the shortest that reads
//! back to the same `f64` bit for bit, with an exponent when that is
//! shorter; non-finite values as `NaN`, `inf`, `-inf`.

/// Append `v` to `out`.
pub fn push(out: &mut String, v: f64) {
    // Writing to a `String` cannot fail.
    let _ = rotor_sim::number::write_short(out, v);
}

/// One CSV line of numbers after a leading field: `,v1,v2,…`.
pub fn push_fields(out: &mut String, vs: impl IntoIterator<Item = f64>) {
    for v in vs {
        out.push(',');
        push(out, v);
    }
}

/// CSV text written to a file as it is built, a chunk at a time, so that a
/// big table is never held whole in memory.
pub struct Chunked<W: std::io::Write> {
    text: String,
    out: W,
}

/// The text gathered before it is written out.
const CHUNK: usize = 1 << 16;

impl<W: std::io::Write> Chunked<W> {
    /// Start the table on `out`.
    pub fn new(out: W) -> Self {
        Chunked {
            text: String::with_capacity(2 * CHUNK),
            out,
        }
    }

    /// The text of the row being built.
    pub fn text(&mut self) -> &mut String {
        &mut self.text
    }

    /// End the row (a newline); write the text out when a chunk is full.
    pub fn end_row(&mut self) -> std::io::Result<()> {
        self.text.push('\n');
        if self.text.len() >= CHUNK {
            self.out.write_all(self.text.as_bytes())?;
            self.text.clear();
        }
        Ok(())
    }

    /// Write out the rest.
    pub fn finish(mut self) -> std::io::Result<()> {
        self.out.write_all(self.text.as_bytes())
    }
}
