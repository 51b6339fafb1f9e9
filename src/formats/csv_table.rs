//! CSV tables with named columns, as every poselab CSV input is read.
//!
//! Accepted (FORMATS.md): a UTF-8 byte-order mark, CRLF line ends, quoted
//! fields, columns in any order (found by header name), a missing final
//! newline, blank lines. Refused with the line and the column: unknown,
//! missing or duplicate columns, rows with the wrong number of fields,
//! numbers that do not parse or are not finite. (Hand-written rather than
//! the `csv` crate because its line counter skips blank lines, and every
//! message here must name the real line.)

use super::FormatError;

/// One data row, fields in the order of the table's `columns`.
#[derive(Debug, Clone, PartialEq)]
pub struct CsvRow {
    /// 1-based line of the row in the file (the header is line 1).
    pub line: u64,
    fields: Vec<String>,
}

/// A parsed table whose columns are exactly the required plus any of the
/// optional ones.
#[derive(Debug, Clone, PartialEq)]
pub struct CsvTable {
    file: String,
    columns: Vec<String>,
    /// The data rows.
    pub rows: Vec<CsvRow>,
}

impl CsvTable {
    /// Parses `text` (the contents of `file`). Every name in `required` must
    /// be a column; names in `optional` may be; anything else is refused.
    pub fn parse(
        text: &str,
        file: &str,
        required: &[&str],
        optional: &[&str],
    ) -> Result<Self, FormatError> {
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let mut records = split_records(text, file)?.into_iter();
        let (header_line, header) = loop {
            match records.next() {
                None => {
                    return Err(FormatError::at(
                        file,
                        Some(1),
                        None,
                        "empty file: no header line",
                    ))
                }
                Some((_, r)) if r.iter().all(String::is_empty) => continue,
                Some(r) => break r,
            }
        };
        let names = header;
        for (i, name) in names.iter().enumerate() {
            if !required.contains(&name.as_str()) && !optional.contains(&name.as_str()) {
                let mut expected: Vec<&str> = required.to_vec();
                expected.extend_from_slice(optional);
                return Err(FormatError::at(
                    file,
                    Some(header_line),
                    Some(name),
                    format!("unknown column (expected: {})", expected.join(",")),
                ));
            }
            if names[..i].contains(name) {
                return Err(FormatError::at(
                    file,
                    Some(header_line),
                    Some(name),
                    "duplicate column",
                ));
            }
        }
        if let Some(missing) = required.iter().find(|r| !names.iter().any(|n| n == *r)) {
            return Err(FormatError::at(
                file,
                Some(header_line),
                Some(missing),
                "missing column",
            ));
        }
        let mut rows = Vec::new();
        for (line, fields) in records {
            if fields.iter().all(String::is_empty) {
                continue;
            }
            if fields.len() != names.len() {
                return Err(FormatError::at(
                    file,
                    Some(line),
                    None,
                    format!("{} fields, the header has {}", fields.len(), names.len()),
                ));
            }
            rows.push(CsvRow { line, fields });
        }
        Ok(Self {
            file: file.to_string(),
            columns: names,
            rows,
        })
    }

    /// Whether the file has this column.
    pub fn has_column(&self, column: &str) -> bool {
        self.columns.iter().any(|c| c == column)
    }

    /// The text of a field. `column` must be a required or present column
    /// (asking for another one is an error naming it).
    pub fn text<'a>(&self, row: &'a CsvRow, column: &str) -> Result<&'a str, FormatError> {
        let i = self
            .columns
            .iter()
            .position(|c| c == column)
            .ok_or_else(|| {
                FormatError::at(&self.file, Some(row.line), Some(column), "no such column")
            })?;
        Ok(&row.fields[i])
    }

    /// A field as a finite `f64`.
    pub fn number(&self, row: &CsvRow, column: &str) -> Result<f64, FormatError> {
        let text = self.text(row, column)?;
        let value: f64 = text.parse().map_err(|_| {
            FormatError::at(
                &self.file,
                Some(row.line),
                Some(column),
                format!("'{text}' is not a number"),
            )
        })?;
        if !value.is_finite() {
            return Err(FormatError::at(
                &self.file,
                Some(row.line),
                Some(column),
                format!("'{text}' is not a finite number"),
            ));
        }
        Ok(value)
    }

    /// A field as a non-negative integer.
    pub fn integer(&self, row: &CsvRow, column: &str) -> Result<u64, FormatError> {
        let text = self.text(row, column)?;
        text.parse().map_err(|_| {
            FormatError::at(
                &self.file,
                Some(row.line),
                Some(column),
                format!("'{text}' is not a non-negative integer"),
            )
        })
    }

    /// An error about a row, for checks the caller makes.
    pub fn error(
        &self,
        row: &CsvRow,
        column: Option<&str>,
        message: impl Into<String>,
    ) -> FormatError {
        FormatError::at(&self.file, Some(row.line), column, message)
    }
}

/// Splits CSV text into records of trimmed fields, each with the 1-based
/// line it starts on. RFC 4180 quoting: a field in double quotes may hold
/// commas, doubled quotes and line breaks; CR, LF and CRLF all end a record.
fn split_records(text: &str, file: &str) -> Result<Vec<(u64, Vec<String>)>, FormatError> {
    let mut records = Vec::new();
    let mut fields = Vec::new();
    let mut field = String::new();
    let mut quoted = false;
    let mut was_quoted = false;
    let mut line = 1u64;
    let mut record_line = 1u64;
    let mut chars = text.chars().peekable();
    let finish_field = |field: &mut String, was_quoted: bool, fields: &mut Vec<String>| {
        let value = if was_quoted {
            field.clone()
        } else {
            field.trim().to_string()
        };
        fields.push(value);
        field.clear();
    };
    while let Some(c) = chars.next() {
        if quoted {
            match c {
                '"' if chars.peek() == Some(&'"') => {
                    chars.next();
                    field.push('"');
                }
                '"' => quoted = false,
                '\n' => {
                    line += 1;
                    field.push(c);
                }
                _ => field.push(c),
            }
            continue;
        }
        match c {
            '"' if field.trim().is_empty() && !was_quoted => {
                field.clear();
                quoted = true;
                was_quoted = true;
            }
            ',' => {
                finish_field(&mut field, was_quoted, &mut fields);
                was_quoted = false;
            }
            '\r' | '\n' => {
                if c == '\r' && chars.peek() == Some(&'\n') {
                    chars.next();
                }
                finish_field(&mut field, was_quoted, &mut fields);
                was_quoted = false;
                records.push((record_line, std::mem::take(&mut fields)));
                line += 1;
                record_line = line;
            }
            _ if was_quoted && !c.is_whitespace() => {
                return Err(FormatError::at(
                    file,
                    Some(line),
                    None,
                    "text after a closing quote",
                ));
            }
            _ if was_quoted => {}
            _ => field.push(c),
        }
    }
    if quoted {
        return Err(FormatError::at(
            file,
            Some(record_line),
            None,
            "unterminated quoted field",
        ));
    }
    if !field.is_empty() || was_quoted || !fields.is_empty() {
        finish_field(&mut field, was_quoted, &mut fields);
        records.push((record_line, fields));
    }
    Ok(records)
}

#[cfg(test)]
mod tests {
    use super::*;

    const COLS: &[&str] = &["point", "x", "y"];

    #[test]
    fn bom_crlf_quotes_reordered_columns_and_no_final_newline() {
        let text = "\u{feff}y,\"point\",x\r\n2.5,\"P1\",1\r\n\r\n-3e-2,P2,4";
        let t = CsvTable::parse(text, "m.csv", COLS, &[]).unwrap();
        assert_eq!(t.rows.len(), 2);
        assert_eq!(t.text(&t.rows[0], "point").unwrap(), "P1");
        assert_eq!(t.number(&t.rows[0], "y").unwrap(), 2.5);
        assert_eq!(t.number(&t.rows[1], "y").unwrap(), -0.03);
        assert_eq!(t.rows[0].line, 2, "{t:?}");
        assert_eq!(t.rows[1].line, 4, "{t:?}");
    }

    #[test]
    fn column_errors_name_the_column_and_line() {
        let e = CsvTable::parse("point,x,y,w\n", "m.csv", COLS, &[]).unwrap_err();
        assert_eq!((e.line, e.place.as_deref()), (Some(1), Some("w")));
        let e = CsvTable::parse("point,x,x,y\n", "m.csv", COLS, &[]).unwrap_err();
        assert!(e.message.contains("duplicate"), "{e}");
        let e = CsvTable::parse("point,x\n", "m.csv", COLS, &[]).unwrap_err();
        assert_eq!(e.place.as_deref(), Some("y"));
        assert!(matches!(
            CsvTable::parse("", "m.csv", COLS, &[]),
            Err(FormatError { line: Some(1), ref message, .. }) if message.contains("empty file")
        ));
        assert!(CsvTable::parse("point,x,y,w\n", "m.csv", COLS, &["w"]).is_ok());
    }

    #[test]
    fn value_errors_name_line_and_column() {
        let t = CsvTable::parse(
            "point,x,y\nP1,1,2\nP1,abc,2\nP1,1,NaN\n",
            "m.csv",
            COLS,
            &[],
        )
        .unwrap();
        let e = t.number(&t.rows[1], "x").unwrap_err();
        assert_eq!(e.to_string(), "m.csv:3: x: 'abc' is not a number");
        let e = t.number(&t.rows[2], "y").unwrap_err();
        assert_eq!((e.line, e.place.as_deref()), (Some(4), Some("y")));
        let e = CsvTable::parse("point,x,y\nP1,1\n", "m.csv", COLS, &[]).unwrap_err();
        assert_eq!(e.line, Some(2));
        let e = CsvTable::parse("point,x,y\n\"P1,1,2\n", "m.csv", COLS, &[]).unwrap_err();
        assert!(e.message.contains("unterminated"), "{e}");
        let e = CsvTable::parse("point,x,y\n\"P1\"x,1,2\n", "m.csv", COLS, &[]).unwrap_err();
        assert_eq!(e.line, Some(2));
        let t = CsvTable::parse("point,x,y\n\"P,\"\"1\"\"\",1,2", "m.csv", COLS, &[]).unwrap();
        assert_eq!(t.text(&t.rows[0], "point").unwrap(), "P,\"1\"");
    }
}
