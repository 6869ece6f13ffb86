//! Aligned plain-text tables for matrices and key/value summaries.

use crate::Mat;

pub use super::format::num;

/// A matrix as aligned rows, each prefixed by `indent`.
pub fn matrix(m: &Mat, indent: &str) -> String {
    let cells: Vec<Vec<String>> = (0..m.nrows())
        .map(|i| (0..m.ncols()).map(|j| num(m[(i, j)])).collect())
        .collect();
    let width = cells
        .iter()
        .flat_map(|r| r.iter().map(|c| c.len()))
        .max()
        .unwrap_or(0);
    let mut out = String::new();
    for row in cells {
        out.push_str(indent);
        out.push('[');
        let parts: Vec<String> = row.iter().map(|c| format!("{c:>width$}")).collect();
        out.push_str(&parts.join("  "));
        out.push_str("]\n");
    }
    out
}

/// A titled matrix block.
pub fn titled_matrix(title: &str, m: &Mat) -> String {
    format!(
        "{title} ({}x{}):\n{}",
        m.nrows(),
        m.ncols(),
        matrix(m, "  ")
    )
}

/// Key/value lines with the keys padded to a common width.
pub fn key_values(rows: &[(&str, String)]) -> String {
    let width = rows.iter().map(|(k, _)| k.len()).max().unwrap_or(0);
    rows.iter()
        .map(|(k, v)| format!("  {k:<width$}  {v}\n"))
        .collect()
}

/// A table with a header row; columns right-aligned.
pub fn grid<H: AsRef<str>>(header: &[H], rows: &[Vec<String>]) -> String {
    let ncol = header.len();
    let mut widths: Vec<usize> = header.iter().map(|h| h.as_ref().len()).collect();
    for r in rows {
        for (j, c) in r.iter().enumerate().take(ncol) {
            widths[j] = widths[j].max(c.len());
        }
    }
    let line = |cells: &mut dyn Iterator<Item = &str>| -> String {
        let parts: Vec<String> = cells
            .enumerate()
            .map(|(j, c)| format!("{c:>w$}", w = widths.get(j).copied().unwrap_or(0)))
            .collect();
        format!("  {}\n", parts.join("  "))
    };
    let mut out = line(&mut header.iter().map(AsRef::as_ref));
    let total: usize = widths.iter().sum::<usize>() + 2 * ncol.saturating_sub(1);
    out.push_str(&format!("  {}\n", "-".repeat(total)));
    for r in rows {
        out.push_str(&line(&mut r.iter().map(String::as_str)));
    }
    out
}

/// Eigenvalue pairs `(re, im)` as `a ± bi` strings.
pub fn complex_list(ev: &[(f64, f64)]) -> String {
    ev.iter()
        .map(|(re, im)| {
            if *im == 0.0 {
                num(*re)
            } else if *im > 0.0 {
                format!("{}+{}i", num(*re), num(*im))
            } else {
                format!("{}-{}i", num(*re), num(-im))
            }
        })
        .collect::<Vec<_>>()
        .join(", ")
}
