//! `.npz` files: named arrays in numpy's own format (a zip of `.npy`
//! files, stored uncompressed, as `numpy.savez` writes them), readable with
//! `numpy.load(path)` without pickle. Numbers keep every bit (`<f8`,
//! complex `<c16`); words are `<U` strings.
//!
//! Each array is written to the file as it is added: only one array is held
//! in memory besides the data it is made from.

use std::borrow::Borrow;
use std::cell::RefCell;
use std::io::{self, Seek, Write};
use std::marker::PhantomData;

use npyz::{AutoSerialize, DType, WriterBuilder as _};
use rotor_sim::c64;
use zip::write::SimpleFileOptions;

/// An `.npz` file being written to `W`.
pub struct Npz<W: Write + Seek> {
    zip: zip::ZipWriter<W>,
}

impl<W: Write + Seek> Npz<W> {
    /// Start an empty archive on `out`.
    pub fn new(out: W) -> Self {
        Npz {
            zip: zip::ZipWriter::new(out),
        }
    }

    /// The real array `name`, of `shape`, its elements in row-major order.
    pub fn real(
        &mut self,
        name: &str,
        shape: &[usize],
        data: impl IntoIterator<Item = f64>,
    ) -> io::Result<()> {
        self.array::<f64, _>(name, shape, 8, f64::default_dtype(), data)
    }

    /// The complex array `name`, of `shape`, in row-major order.
    pub fn complex(
        &mut self,
        name: &str,
        shape: &[usize],
        data: impl IntoIterator<Item = c64>,
    ) -> io::Result<()> {
        self.array::<c64, _>(name, shape, 16, c64::default_dtype(), data)
    }

    /// The array of words `name`, of `shape`, in row-major order (`<U` with
    /// the longest word's length).
    pub fn words<'a>(
        &mut self,
        name: &str,
        shape: &[usize],
        data: impl IntoIterator<Item = &'a str> + Clone,
    ) -> io::Result<()> {
        let longest = data.clone().into_iter().map(|w| w.chars().count()).max();
        let len = longest.unwrap_or(0).max(1);
        let dtype: npyz::TypeStr = format!("<U{len}")
            .parse()
            .map_err(|e| io::Error::other(format!("{e}")))?;
        let words = data.into_iter().map(Word);
        self.array::<Word, _>(name, shape, 4 * len, DType::Plain(dtype), words)
    }

    fn array<T: npyz::Serialize + ?Sized, I: Borrow<T>>(
        &mut self,
        name: &str,
        shape: &[usize],
        item_bytes: usize,
        dtype: DType,
        data: impl IntoIterator<Item = I>,
    ) -> io::Result<()> {
        let bytes = shape.iter().product::<usize>() * item_bytes;
        let options = SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Stored)
            .large_file(bytes >= u32::MAX as usize / 2);
        self.zip
            .start_file(format!("{name}.npy"), options)
            .map_err(io::Error::other)?;
        // The array is built in memory and handed to the zip writer whole:
        // element by element, each write would be a CRC update and a system
        // call.
        let shape: Vec<u64> = shape.iter().map(|&n| n as u64).collect();
        let mut npy = Vec::with_capacity(bytes + 128);
        let mut w = npyz::WriteOptions::<T>::new()
            .dtype(dtype)
            .shape(&shape)
            .writer(&mut npy)
            .begin_nd()?;
        for x in data {
            w.push(x.borrow())?;
        }
        w.finish()?;
        self.zip.write_all(&npy)
    }

    /// Write the archive's directory; the file is then complete.
    pub fn finish(self) -> io::Result<W> {
        self.zip.finish().map_err(io::Error::other)
    }
}

/// A word of a `<U` array: its characters as UTF-32 code units, padded
/// with zeros to the array's width. (npyz's own `str` writer hands the
/// writer each code unit on its own, through a virtual call: for the
/// labels of a Campbell diagram, a tenth of the command.)
struct Word<'a>(&'a str);

/// Writes [`Word`]s of `units` code units, each with one write of `buf`.
struct WordWriter<'a> {
    units: usize,
    buf: RefCell<Vec<u8>>,
    word: PhantomData<Word<'a>>,
}

impl<'a> npyz::Serialize for Word<'a> {
    type TypeWriter = WordWriter<'a>;

    fn writer(dtype: &DType) -> Result<WordWriter<'a>, npyz::DTypeError> {
        match dtype {
            DType::Plain(t)
                if t.type_char() == npyz::TypeChar::UnicodeStr
                    && t.endianness() == npyz::Endianness::Little =>
            {
                Ok(WordWriter {
                    units: usize::try_from(t.size_field())
                        .map_err(|_| npyz::DTypeError::custom("a <U width beyond memory"))?,
                    buf: RefCell::new(Vec::new()),
                    word: PhantomData,
                })
            }
            _ => Err(npyz::DTypeError::custom(
                "words are written as little-endian <U strings",
            )),
        }
    }
}

impl<'a> npyz::TypeWrite for WordWriter<'a> {
    type Value = Word<'a>;

    fn write_one<W: Write>(&self, mut w: W, word: &Word<'a>) -> io::Result<()> {
        let mut buf = self.buf.borrow_mut();
        buf.clear();
        for c in word.0.chars() {
            buf.extend_from_slice(&u32::from(c).to_le_bytes());
        }
        if buf.len() > 4 * self.units {
            return Err(io::Error::other(format!(
                "the word `{}` is longer than the array's {} characters",
                word.0, self.units
            )));
        }
        buf.resize(4 * self.units, 0);
        w.write_all(&buf)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The archive's entries and their `.npy` headers, read back with the
    /// zip reader (numpy itself reads them in the CLI tests).
    #[test]
    fn arrays_read_back() {
        let mut npz = Npz::new(io::Cursor::new(Vec::new()));
        npz.real("f_hz", &[3], [1.0, 2.5, -0.0]).unwrap();
        npz.complex("H", &[2, 1], [c64::new(1.0, -2.0), c64::new(0.5, 3.0)])
            .unwrap();
        npz.words("whirl", &[3], ["forward", "image", "ν_s²"])
            .unwrap();
        let bytes = npz.finish().unwrap().into_inner();
        let mut zip = zip::ZipArchive::new(io::Cursor::new(bytes)).unwrap();
        let names: Vec<String> = zip.file_names().map(String::from).collect();
        assert_eq!(names.len(), 3);
        for name in ["f_hz.npy", "H.npy", "whirl.npy"] {
            let mut f = zip.by_name(name).unwrap();
            let mut data = Vec::new();
            io::Read::read_to_end(&mut f, &mut data).unwrap();
            let npy = npyz::NpyFile::new(&data[..]).unwrap();
            match name {
                "f_hz.npy" => {
                    assert_eq!(npy.shape(), &[3]);
                    let v: Vec<f64> = npy.into_vec().unwrap();
                    assert_eq!(
                        v.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
                        [1.0f64, 2.5, -0.0].map(f64::to_bits)
                    );
                }
                "H.npy" => {
                    assert_eq!(npy.shape(), &[2, 1]);
                    let v: Vec<c64> = npy.into_vec().unwrap();
                    assert_eq!(v, [c64::new(1.0, -2.0), c64::new(0.5, 3.0)]);
                }
                _ => {
                    assert_eq!(npy.dtype().descr(), "'<U7'");
                    let v: Vec<String> = npy.into_vec().unwrap();
                    assert_eq!(v, ["forward", "image", "ν_s²"]);
                }
            }
        }
    }
}
