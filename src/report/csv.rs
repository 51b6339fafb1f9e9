//! The certificate's CSV (FORMATS.md "Test certificates"): every number of
//! the PDF's result tables, one row per value, with the same digits
//! ([`ResultRow::value_text`] formats both).
//!
//! ```text
//! section,item,quantity,value,unit,expanded_uncertainty,coverage_factor
//! pose characteristics,P1,RP,0.0213,mm,0.0021,2.05
//! drift,P1,dRP,0.0031,mm,,
//! ```
//!
//! Fields holding a comma, a quote or a line break are quoted (RFC 4180);
//! lines end with `\n`.

use super::model::{Certificate, ResultRow};

/// The CSV header.
pub const CSV_HEADER: &str =
    "section,item,quantity,value,unit,expanded_uncertainty,coverage_factor";

/// The CSV text of a certificate's results.
pub fn to_csv(certificate: &Certificate) -> String {
    let mut out = String::from(CSV_HEADER);
    out.push('\n');
    for r in &certificate.results {
        out.push_str(&csv_line(r));
        out.push('\n');
    }
    out
}

fn csv_line(r: &ResultRow) -> String {
    [
        r.section.clone(),
        r.item.clone(),
        r.quantity.clone(),
        r.value_text(),
        r.unit.clone(),
        r.expanded_text(),
        r.coverage_factor_text(),
    ]
    .iter()
    .map(|f| quote(f))
    .collect::<Vec<_>>()
    .join(",")
}

fn quote(field: &str) -> String {
    if field.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", field.replace('"', "\"\""))
    } else {
        field.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::formats::csv_table::CsvTable;
    use crate::report::test_support::sample_certificate;

    #[test]
    fn every_row_reads_back_with_the_same_digits() {
        let mut cert = sample_certificate();
        cert.results[0].item = "P1, \"left\"".into();
        let text = to_csv(&cert);
        let columns = [
            "section",
            "item",
            "quantity",
            "value",
            "unit",
            "expanded_uncertainty",
            "coverage_factor",
        ];
        let table = CsvTable::parse(&text, "c.csv", &columns, &[]).unwrap();
        assert_eq!(table.rows.len(), cert.results.len());
        for (row, r) in table.rows.iter().zip(&cert.results) {
            assert_eq!(table.text(row, "item").unwrap(), r.item);
            assert_eq!(table.text(row, "value").unwrap(), r.value_text());
            assert_eq!(
                table.text(row, "expanded_uncertainty").unwrap(),
                r.expanded_text()
            );
            assert_eq!(
                table.text(row, "coverage_factor").unwrap(),
                r.coverage_factor_text()
            );
        }
        assert!(text.starts_with(CSV_HEADER));
    }
}
