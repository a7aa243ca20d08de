//! The ESRI ASCII grid reader.
//!
//! Accepted: header keys in any case (`ncols`, `nrows`, `xllcorner`|`xllcenter`,
//! `yllcorner`|`yllcenter`, `cellsize`, optional `nodata_value`), one key and value per line, in
//! any order; LF or CRLF line ends; values separated by any whitespace; rows north to south.
//! Choices where the format is loose:
//! - `xllcenter`/`yllcenter` give the centre of the lower-left cell; they are shifted by half a
//!   cell to the corner convention of [`Grid`].
//! - Without `nodata_value`, ESRI's documented default, -9999, marks NODATA cells.
//! - NODATA cells become NaN. Values that are not finite numbers (`nan`, `inf`) are refused: a
//!   missing value must be written as the NODATA value.
//! - Rows are normally one per line. If the data has `nrows` non-empty lines, each must hold
//!   `ncols` values (so a short row is named, not silently shifted into the next); otherwise the
//!   values are read as one stream (lines wrapped anywhere) and only their total must match.
//!
//! Files ([`read_ascii_grid_text`], used for `ascii_grid_file`): a name ending in `.gz` (any
//! case) is gzip-decompressed on the fly, so large DEMs can be kept compressed in a repository.
//! The decoder is flate2's default pure-Rust backend (miniz_oxide): no system zlib to install or
//! link, the same on every machine and in the container image.

use crate::model::Grid;
use std::io::Read;
use std::path::Path;

/// The text of an ASCII grid file: read as it is, or gzip-decompressed when the file's name ends
/// in `.gz` (a multi-member gzip file is read whole, as `gzip -d` does). The text must be UTF-8
/// (ASCII grids are plain ASCII).
pub fn read_ascii_grid_text(file: &Path) -> std::io::Result<String> {
    let gzipped = file
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("gz"));
    if !gzipped {
        return std::fs::read_to_string(file);
    }
    let compressed = std::fs::read(file)?;
    let mut text = String::with_capacity(compressed.len().saturating_mul(4));
    flate2::read::MultiGzDecoder::new(compressed.as_slice())
        .read_to_string(&mut text)
        .map_err(|e| std::io::Error::new(e.kind(), format!("gzip: {e}")))?;
    Ok(text)
}

/// Why an ASCII grid was refused. Line numbers count from 1 at the top of the text, header
/// included; rows count from 1 at the first data line.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum AsciiGridError {
    #[error("the header has no `{0}`")]
    MissingKey(&'static str),
    #[error("line {line}: unknown header key `{key}`")]
    UnknownKey { line: usize, key: String },
    #[error("line {line}: `{key}` is given twice")]
    DuplicateKey { line: usize, key: &'static str },
    #[error("line {line}: `{key}` value `{value}` is not {expected}")]
    BadHeaderValue {
        line: usize,
        key: &'static str,
        value: String,
        expected: &'static str,
    },
    #[error("line {line}: the header line `{key}` has {found} values, expected 1")]
    HeaderArity {
        line: usize,
        key: &'static str,
        found: usize,
    },
    #[error("the header has both `{0}` and `{1}`")]
    Conflicting(&'static str, &'static str),
    #[error("ncols x nrows ({ncols} x {nrows}) is too large")]
    TooLarge { ncols: usize, nrows: usize },
    #[error("row {row} (line {line}): value {column} `{value}` is not a finite number")]
    BadValue {
        row: usize,
        line: usize,
        column: usize,
        value: String,
    },
    #[error("row {row} (line {line}) has {found} values, expected {expected}")]
    RowLength {
        row: usize,
        line: usize,
        found: usize,
        expected: usize,
    },
    #[error("found {found} rows of {ncols} values, expected {expected} rows")]
    RowCount {
        found: usize,
        ncols: usize,
        expected: usize,
    },
    #[error("expected {expected} values ({ncols} x {nrows}), found {found}")]
    ValueCount {
        expected: usize,
        ncols: usize,
        nrows: usize,
        found: usize,
    },
}

/// ESRI's default NODATA value when the header gives none.
const DEFAULT_NODATA: f64 = -9999.0;

/// Cut a token for an error message: it may be a whole garbage line.
fn excerpt(token: &str) -> String {
    const MAX: usize = 24;
    match token.char_indices().nth(MAX) {
        Some((i, _)) => format!("{}...", &token[..i]),
        None => token.to_string(),
    }
}

#[derive(Clone, Copy, PartialEq)]
enum Key {
    Ncols,
    Nrows,
    XllCorner,
    XllCenter,
    YllCorner,
    YllCenter,
    Cellsize,
    Nodata,
}

impl Key {
    const ALL: [Key; 8] = [
        Key::Ncols,
        Key::Nrows,
        Key::XllCorner,
        Key::XllCenter,
        Key::YllCorner,
        Key::YllCenter,
        Key::Cellsize,
        Key::Nodata,
    ];
    fn name(self) -> &'static str {
        match self {
            Key::Ncols => "ncols",
            Key::Nrows => "nrows",
            Key::XllCorner => "xllcorner",
            Key::XllCenter => "xllcenter",
            Key::YllCorner => "yllcorner",
            Key::YllCenter => "yllcenter",
            Key::Cellsize => "cellsize",
            Key::Nodata => "nodata_value",
        }
    }
    fn from_token(token: &str) -> Option<Key> {
        Key::ALL
            .into_iter()
            .find(|k| k.name().eq_ignore_ascii_case(token))
    }
}

#[derive(Default)]
struct Header {
    values: [Option<f64>; 8],
}

impl Header {
    fn get(&self, key: Key) -> Option<f64> {
        self.values[key as usize]
    }
}

fn parse_header_number(
    line: usize,
    key: Key,
    value: &str,
    integer: bool,
) -> Result<f64, AsciiGridError> {
    let bad = |expected| AsciiGridError::BadHeaderValue {
        line,
        key: key.name(),
        value: excerpt(value),
        expected,
    };
    if integer {
        let n: usize = value.parse().map_err(|_| bad("a whole number >= 1"))?;
        if n == 0 {
            return Err(bad("a whole number >= 1"));
        }
        return Ok(n as f64);
    }
    let v: f64 = value.parse().map_err(|_| bad("a number"))?;
    if !v.is_finite() {
        return Err(bad("a finite number"));
    }
    if key == Key::Cellsize && v <= 0.0 {
        return Err(bad("a number > 0"));
    }
    Ok(v)
}

/// Read an ESRI ASCII grid. One pass over the text, no allocation per value.
pub fn parse_ascii_grid(text: &str) -> Result<Grid, AsciiGridError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut lines = text.lines().enumerate().peekable();
    let mut header = Header::default();

    // Header: lines whose first token starts with a letter.
    while let Some(&(index, line)) = lines.peek() {
        let mut tokens = line.split_ascii_whitespace();
        let Some(first) = tokens.next() else {
            lines.next();
            continue;
        };
        if !first.starts_with(|c: char| c.is_ascii_alphabetic()) {
            break;
        }
        let line_no = index + 1;
        let key = Key::from_token(first).ok_or_else(|| AsciiGridError::UnknownKey {
            line: line_no,
            key: excerpt(first),
        })?;
        let rest: Vec<&str> = tokens.collect();
        let [value] = rest.as_slice() else {
            return Err(AsciiGridError::HeaderArity {
                line: line_no,
                key: key.name(),
                found: rest.len(),
            });
        };
        if header.get(key).is_some() {
            return Err(AsciiGridError::DuplicateKey {
                line: line_no,
                key: key.name(),
            });
        }
        let integer = matches!(key, Key::Ncols | Key::Nrows);
        header.values[key as usize] = Some(parse_header_number(line_no, key, value, integer)?);
        lines.next();
    }

    let require = |key: Key| {
        header
            .get(key)
            .ok_or(AsciiGridError::MissingKey(key.name()))
    };
    let ncols = require(Key::Ncols)? as usize;
    let nrows = require(Key::Nrows)? as usize;
    let cell_size = require(Key::Cellsize)?;
    let corner = |corner: Key, center: Key, name: &'static str| match (
        header.get(corner),
        header.get(center),
    ) {
        (Some(v), None) => Ok(v),
        (None, Some(v)) => Ok(v - 0.5 * cell_size),
        (None, None) => Err(AsciiGridError::MissingKey(name)),
        (Some(_), Some(_)) => Err(AsciiGridError::Conflicting(corner.name(), center.name())),
    };
    let x0 = corner(Key::XllCorner, Key::XllCenter, "xllcorner or xllcenter")?;
    let y0 = corner(Key::YllCorner, Key::YllCenter, "yllcorner or yllcenter")?;
    let nodata = header.get(Key::Nodata).unwrap_or(DEFAULT_NODATA);
    let expected = ncols
        .checked_mul(nrows)
        .ok_or(AsciiGridError::TooLarge { ncols, nrows })?;

    // Every value takes at least two bytes (a digit and a separator): never reserve more than
    // the text can hold, whatever the header claims.
    let mut values = Vec::with_capacity(expected.min(text.len() / 2 + 1));
    let mut data_rows = 0usize;
    let mut first_bad_row: Option<(usize, usize, usize)> = None;
    for (index, line) in lines {
        let mut count = 0usize;
        for token in line.split_ascii_whitespace() {
            count += 1;
            let v: f64 = match token.parse() {
                Ok(v) if f64::is_finite(v) => v,
                _ => {
                    return Err(AsciiGridError::BadValue {
                        row: data_rows + 1,
                        line: index + 1,
                        column: count,
                        value: excerpt(token),
                    })
                }
            };
            values.push(if v == nodata { f64::NAN } else { v });
        }
        if count == 0 {
            continue;
        }
        data_rows += 1;
        if count != ncols && first_bad_row.is_none() {
            first_bad_row = Some((data_rows, index + 1, count));
        }
    }

    match first_bad_row {
        Some((row, line, found)) if data_rows == nrows => {
            return Err(AsciiGridError::RowLength {
                row,
                line,
                found,
                expected: ncols,
            })
        }
        None if values.len() != expected => {
            return Err(AsciiGridError::RowCount {
                found: data_rows,
                ncols,
                expected: nrows,
            })
        }
        _ if values.len() != expected => {
            return Err(AsciiGridError::ValueCount {
                expected,
                ncols,
                nrows,
                found: values.len(),
            })
        }
        _ => {}
    }
    Ok(Grid {
        x0,
        y0,
        cell_size,
        ncols,
        nrows,
        values,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const SMALL: &str = "ncols 3\nnrows 2\nxllcorner 10\nyllcorner 20\ncellsize 2\nNODATA_value -9999\n1 2 3\n4 -9999 6\n";

    fn err(text: &str) -> String {
        parse_ascii_grid(text).unwrap_err().to_string()
    }

    #[test]
    fn reads_a_small_grid() {
        let g = parse_ascii_grid(SMALL).unwrap();
        assert_eq!(
            (g.x0, g.y0, g.cell_size, g.ncols, g.nrows),
            (10.0, 20.0, 2.0, 3, 2)
        );
        assert_eq!(&g.values[..4], &[1.0, 2.0, 3.0, 4.0]);
        assert!(g.values[4].is_nan());
        assert_eq!(g.values[5], 6.0);
        // First row is the northernmost.
        assert_eq!(g.at(0, 0), 4.0);
        assert_eq!(g.at(0, 1), 1.0);
    }

    #[test]
    fn crlf_case_tabs_and_centres() {
        let text = "NCOLS\t2\r\nNRows 2\r\nXLLCENTER 1\r\nyllCenter 1\r\nCellSize 2\r\n\r\n1\t2\r\n3   4\r\n";
        let g = parse_ascii_grid(text).unwrap();
        assert_eq!((g.x0, g.y0), (0.0, 0.0));
        assert_eq!(g.values, vec![1.0, 2.0, 3.0, 4.0]);
    }

    #[test]
    fn default_nodata_is_esri_minus_9999() {
        let g = parse_ascii_grid("ncols 2\nnrows 1\nxllcorner 0\nyllcorner 0\ncellsize 1\n-9999 5")
            .unwrap();
        assert!(g.values[0].is_nan());
        assert_eq!(g.values[1], 5.0);
    }

    #[test]
    fn wrapped_lines_are_one_stream() {
        let g = parse_ascii_grid(
            "ncols 3\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 1\n1 2\n3 4\n5\n6\n",
        )
        .unwrap();
        assert_eq!(g.values, vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
    }

    #[test]
    fn missing_keys() {
        assert_eq!(
            err("nrows 2\nxllcorner 0\nyllcorner 0\ncellsize 1\n1 2\n"),
            "the header has no `ncols`"
        );
        assert_eq!(
            err("ncols 1\nnrows 1\nyllcorner 0\ncellsize 1\n1\n"),
            "the header has no `xllcorner or xllcenter`"
        );
        assert_eq!(
            err("ncols 1\nnrows 1\nxllcorner 0\nyllcorner 0\n1\n"),
            "the header has no `cellsize`"
        );
        assert_eq!(err(""), "the header has no `ncols`");
    }

    #[test]
    fn bad_header_lines() {
        assert_eq!(
            err("ncols 1\nnrows 1\nxllcorner 0\nyllcorner 0\ncellsize 1\ndx 1\n1\n"),
            "line 6: unknown header key `dx`"
        );
        assert_eq!(err("ncols 1\nncols 1\n"), "line 2: `ncols` is given twice");
        assert_eq!(
            err("ncols 1.5\n"),
            "line 1: `ncols` value `1.5` is not a whole number >= 1"
        );
        assert_eq!(
            err("ncols 0\n"),
            "line 1: `ncols` value `0` is not a whole number >= 1"
        );
        assert_eq!(
            err("ncols 2\nnrows 1\nxllcorner abc\n"),
            "line 3: `xllcorner` value `abc` is not a number"
        );
        assert_eq!(
            err("ncols 2\nnrows 1\ncellsize -2\n"),
            "line 3: `cellsize` value `-2` is not a number > 0"
        );
        assert_eq!(
            err("ncols 2\nnrows\n"),
            "line 2: the header line `nrows` has 0 values, expected 1"
        );
        assert_eq!(
            err("ncols 1\nnrows 1\nxllcorner 0\nxllcenter 0\nyllcorner 0\ncellsize 1\n1\n"),
            "the header has both `xllcorner` and `xllcenter`"
        );
    }

    #[test]
    fn bad_values() {
        let head = "ncols 3\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 1\n";
        assert_eq!(
            err(&format!("{head}1 2 3\n4 x5 6\n")),
            "row 2 (line 7): value 2 `x5` is not a finite number"
        );
        assert_eq!(
            err(&format!("{head}1 2 3\n4 nan 6\n")),
            "row 2 (line 7): value 2 `nan` is not a finite number"
        );
        assert_eq!(
            err(&format!("{head}1 2 3\n4 5 inf\n")),
            "row 2 (line 7): value 3 `inf` is not a finite number"
        );
    }

    #[test]
    fn wrong_counts() {
        let head = "ncols 3\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 1\n";
        assert_eq!(
            err(&format!("{head}1 2\n4 5 6\n")),
            "row 1 (line 6) has 2 values, expected 3"
        );
        assert_eq!(
            err(&format!("{head}1 2 3\n4 5 6 7\n")),
            "row 2 (line 7) has 4 values, expected 3"
        );
        assert_eq!(
            err(&format!("{head}1 2 3\n")),
            "found 1 rows of 3 values, expected 2 rows"
        );
        assert_eq!(
            err(&format!("{head}1 2 3\n4 5 6\n7 8 9\n")),
            "found 3 rows of 3 values, expected 2 rows"
        );
        assert_eq!(
            err(&format!("{head}1 2 3\n4\n5\n")),
            "expected 6 values (3 x 2), found 5"
        );
        assert_eq!(err(head), "found 0 rows of 3 values, expected 2 rows");
        assert_eq!(
            err("ncols 99999999999\nnrows 99999999999\nxllcorner 0\nyllcorner 0\ncellsize 1\n1\n"),
            "ncols x nrows (99999999999 x 99999999999) is too large"
        );
    }

    #[test]
    fn mixed_case_nodata_crlf_and_errors_named_with_crlf() {
        let g = parse_ascii_grid(
            "ncols 2\r\nnrows 2\r\nxllcorner 0\r\nyllcenter 0.5\r\ncellsize 1\r\nNoData_Value -1\r\n-1 2\r\n3 -1.0\r\n",
        )
        .unwrap();
        assert_eq!(g.y0, 0.0);
        assert!(g.values[0].is_nan() && g.values[3].is_nan());
        assert_eq!((g.values[1], g.values[2]), (2.0, 3.0));
        let head = "ncols 2\r\nnrows 2\r\nxllcorner 0\r\nyllcorner 0\r\ncellsize 1\r\n";
        assert_eq!(
            err(&format!("{head}1 2\r\n3\r\n")),
            "row 2 (line 7) has 1 values, expected 2"
        );
        assert_eq!(
            err("ncols 2\r\nxllcorner 0\r\nyllcorner 0\r\ncellsize 1\r\n1 2\r\n"),
            "the header has no `nrows`"
        );
        assert_eq!(
            err("ncols 1\r\nnrows 1\r\nxllcorner 0\r\ncellsize 1\r\n1\r\n"),
            "the header has no `yllcorner or yllcenter`"
        );
    }

    // The EA benchmark DEMs (data/ea) are read in tests/ea_data.rs.
}
