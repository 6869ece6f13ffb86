//! A small document model for the reproduction report of `advobs reproduce` (headings,
//! paragraphs, lists, tables, verdicts, figures) and its two renderings: Markdown
//! ([`to_markdown`]) and a self-contained HTML page ([`to_html`]: inline CSS, figures as inline
//! SVG, no network access).
//!
//! Inline text supports two markups, in both renderings: `` `code` `` and `**bold**`. Everything
//! else is text (escaped for HTML).

use std::fmt::Write as _;

/// A report: a title and blocks, in order.
#[derive(Debug, Clone, Default)]
pub struct Document {
    /// Title (the page's `<h1>` and `<title>`).
    pub title: String,
    /// The content.
    pub blocks: Vec<Block>,
}

/// One block of a report.
#[derive(Debug, Clone)]
pub enum Block {
    /// A section heading (`level` 2 or 3; the title is level 1).
    Heading {
        /// 2 = section, 3 = subsection.
        level: u8,
        /// The text.
        text: String,
        /// Anchor id (HTML) for links from the table of contents.
        id: String,
    },
    /// A paragraph of inline text.
    Paragraph(String),
    /// A bulleted list of inline texts.
    List(Vec<String>),
    /// A table.
    Table(Table),
    /// Checks of qualitative claims: "holds" / "does not hold" from the numbers.
    Checks(Vec<Check>),
    /// A figure (inline SVG in HTML, the PNG in Markdown).
    Figure(FigureRef),
    /// Preformatted text (matrices, logs).
    Pre(String),
    /// A highlighted status line (green when `ok`, red otherwise).
    Status {
        /// Whether the status is good.
        ok: bool,
        /// Inline text.
        text: String,
    },
}

/// A table with a header row.
#[derive(Debug, Clone, Default)]
pub struct Table {
    /// Caption above the table (inline text).
    pub caption: Option<String>,
    /// Column headers.
    pub header: Vec<String>,
    /// Rows of cells (inline text).
    pub rows: Vec<Vec<String>>,
    /// Rows to shade as reference values in HTML (e.g. the paper's printed numbers; label them
    /// in their first cell, Markdown shows them as plain rows).
    pub reference_rows: Vec<usize>,
}

impl Table {
    /// A table with the column `header` and the `rows`, no caption and no reference rows.
    pub fn new<H: Into<String>>(
        header: impl IntoIterator<Item = H>,
        rows: Vec<Vec<String>>,
    ) -> Self {
        Table {
            caption: None,
            header: header.into_iter().map(Into::into).collect(),
            rows,
            reference_rows: Vec::new(),
        }
    }

    /// The table with `caption` above it.
    pub fn captioned(self, caption: impl Into<String>) -> Self {
        Table {
            caption: Some(caption.into()),
            ..self
        }
    }
}

/// One checked claim.
#[derive(Debug, Clone)]
pub struct Check {
    /// The claim, e.g. "Alg. 2 drives the smallest eigenvalue down by at least 10x".
    pub claim: String,
    /// Whether the numbers support it.
    pub holds: bool,
    /// The numbers behind the verdict.
    pub evidence: String,
}

/// A figure written next to the report.
#[derive(Debug, Clone)]
pub struct FigureRef {
    /// Anchor id.
    pub id: String,
    /// Short alternative text (plain).
    pub alt: String,
    /// Caption (inline text).
    pub caption: String,
    /// The SVG document, inlined in HTML.
    pub svg: String,
    /// Path of the PNG relative to the report.
    pub png_path: String,
    /// Path of the SVG relative to the report.
    pub svg_path: String,
}

/// "holds" / "does not hold".
pub fn verdict(holds: bool) -> &'static str {
    if holds { "holds" } else { "does not hold" }
}

/// Escape text for HTML.
pub fn escape_html(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            _ => out.push(c),
        }
    }
    out
}

/// Inline markup to HTML: `` `code` `` and `**bold**`; everything else escaped.
pub fn inline_html(s: &str) -> String {
    let mut out = String::new();
    let mut rest = s;
    let mut bold = false;
    while !rest.is_empty() {
        let tick = rest.find('`');
        let star = rest.find("**");
        match (tick, star) {
            (Some(t), s2) if s2.is_none_or(|s2| t < s2) => {
                out.push_str(&escape_html(&rest[..t]));
                let after = &rest[t + 1..];
                match after.find('`') {
                    Some(end) => {
                        let _ = write!(out, "<code>{}</code>", escape_html(&after[..end]));
                        rest = &after[end + 1..];
                    }
                    None => {
                        out.push_str(&escape_html(&rest[t..]));
                        rest = "";
                    }
                }
            }
            (_, Some(s2)) => {
                out.push_str(&escape_html(&rest[..s2]));
                out.push_str(if bold { "</strong>" } else { "<strong>" });
                bold = !bold;
                rest = &rest[s2 + 2..];
            }
            _ => {
                out.push_str(&escape_html(rest));
                rest = "";
            }
        }
    }
    if bold {
        out.push_str("</strong>");
    }
    out
}

fn md_cell(s: &str) -> String {
    s.replace('|', "\\|").replace('\n', " ")
}

/// Render as GitHub-flavoured Markdown (figures as PNG images with a link to the SVG).
pub fn to_markdown(doc: &Document) -> String {
    let mut out = format!("# {}\n\n", doc.title);
    for b in &doc.blocks {
        match b {
            Block::Heading { level, text, .. } => {
                let _ = writeln!(out, "{} {text}\n", "#".repeat(*level as usize));
            }
            Block::Paragraph(t) => {
                let _ = writeln!(out, "{t}\n");
            }
            Block::List(items) => {
                for i in items {
                    let _ = writeln!(out, "- {i}");
                }
                out.push('\n');
            }
            Block::Table(t) => {
                if let Some(c) = &t.caption {
                    let _ = writeln!(out, "{c}\n");
                }
                let _ = writeln!(
                    out,
                    "| {} |",
                    t.header
                        .iter()
                        .map(|h| md_cell(h))
                        .collect::<Vec<_>>()
                        .join(" | ")
                );
                let _ = writeln!(
                    out,
                    "|{}|",
                    t.header
                        .iter()
                        .enumerate()
                        .map(|(j, _)| if j == 0 { "---" } else { "---:" })
                        .collect::<Vec<_>>()
                        .join("|")
                );
                for r in &t.rows {
                    let cells: Vec<String> = r.iter().map(|c| md_cell(c)).collect();
                    let _ = writeln!(out, "| {} |", cells.join(" | "));
                }
                out.push('\n');
            }
            Block::Checks(checks) => {
                let _ = writeln!(out, "| claim | verdict | numbers |\n|---|---|---|");
                for c in checks {
                    let _ = writeln!(
                        out,
                        "| {} | **{}** | {} |",
                        md_cell(&c.claim),
                        verdict(c.holds),
                        md_cell(&c.evidence)
                    );
                }
                out.push('\n');
            }
            Block::Figure(f) => {
                let _ = writeln!(
                    out,
                    "![{}]({})\n\n{} ([SVG]({}))\n",
                    f.alt.replace(['[', ']', '|'], ""),
                    f.png_path,
                    f.caption,
                    f.svg_path
                );
            }
            Block::Pre(t) => {
                let _ = writeln!(out, "```text\n{}\n```\n", t.trim_end());
            }
            Block::Status { ok, text } => {
                let _ = writeln!(out, "> {} {text}\n", if *ok { "✅" } else { "❌" });
            }
        }
    }
    out
}

const CSS: &str = r#"
:root { --fg: #1d2125; --muted: #5a6570; --line: #d7dce1; --bg-alt: #f5f7f9; --ok: #1a7f37;
        --bad: #c0392b; --ref: #fff8e1; --accent: #0b5cad; }
* { box-sizing: border-box; }
body { margin: 0; color: var(--fg); background: #fff;
       font: 16px/1.55 -apple-system, "Segoe UI", "DejaVu Sans", Helvetica, Arial, sans-serif; }
main { max-width: 1180px; margin: 0 auto; padding: 24px 32px 64px; }
h1 { font-size: 1.9em; margin: 0.2em 0 0.4em; }
h2 { font-size: 1.4em; margin: 1.8em 0 0.5em; padding-bottom: 0.2em; border-bottom: 2px solid var(--line); }
h3 { font-size: 1.15em; margin: 1.4em 0 0.4em; }
p { margin: 0.5em 0 0.8em; max-width: 60em; }
ul { margin: 0.3em 0 1em; padding-left: 1.4em; max-width: 60em; }
li { margin: 0.15em 0; }
code { font: 0.9em/1.3 "DejaVu Sans Mono", Menlo, Consolas, monospace; background: var(--bg-alt);
       padding: 0.05em 0.3em; border-radius: 3px; }
pre { font: 0.85em/1.35 "DejaVu Sans Mono", Menlo, Consolas, monospace; background: var(--bg-alt);
      border: 1px solid var(--line); border-radius: 4px; padding: 10px 12px; overflow-x: auto; }
table { border-collapse: collapse; margin: 0.4em 0 1.2em; font-size: 0.92em; }
caption { caption-side: top; text-align: left; font-weight: 600; padding: 0 0 6px; color: var(--fg); }
th, td { border: 1px solid var(--line); padding: 4px 10px; vertical-align: top; }
th { background: #eef1f4; text-align: center; font-weight: 600; }
td { text-align: right; font-variant-numeric: tabular-nums; }
td:first-child { text-align: left; }
td.text { text-align: left; }
tr:nth-child(even) td { background: #fafbfc; }
tr.ref td { background: var(--ref); font-style: italic; }
.badge { display: inline-block; padding: 1px 8px; border-radius: 10px; font-weight: 600;
         font-size: 0.88em; white-space: nowrap; color: #fff; }
.badge.ok { background: var(--ok); }
.badge.bad { background: var(--bad); }
.status { padding: 8px 12px; border-radius: 4px; margin: 0.6em 0 1em; border-left: 5px solid; }
.status.ok { background: #e9f6ec; border-color: var(--ok); }
.status.bad { background: #fdecea; border-color: var(--bad); }
figure { margin: 1em 0 1.6em; }
figure svg { width: 100%; height: auto; display: block; border: 1px solid var(--line); border-radius: 4px; }
figcaption { color: var(--muted); font-size: 0.92em; margin-top: 6px; max-width: 60em; }
nav.toc { background: var(--bg-alt); border: 1px solid var(--line); border-radius: 4px;
          padding: 8px 16px; margin: 0.5em 0 1em; font-size: 0.95em; }
nav.toc ul { margin: 0.2em 0; }
a { color: var(--accent); }
table.checks td:nth-child(2) { text-align: center; }
table.checks td { text-align: left; }
td code { white-space: nowrap; }
"#;

/// Render as a self-contained HTML page: inline CSS, figures as inline SVG, no scripts, no
/// external resources (the links to the PNG/SVG files next to the report are optional extras).
pub fn to_html(doc: &Document) -> String {
    let mut body = String::new();
    // Table of contents from the level-2 headings.
    let toc: Vec<(&str, &str)> = doc
        .blocks
        .iter()
        .filter_map(|b| match b {
            Block::Heading { level: 2, text, id } => Some((id.as_str(), text.as_str())),
            _ => None,
        })
        .collect();
    let mut toc_written = false;
    for b in &doc.blocks {
        if !toc_written && matches!(b, Block::Heading { level: 2, .. }) && !toc.is_empty() {
            body.push_str("<nav class=\"toc\"><strong>Contents</strong><ul>\n");
            for (id, text) in &toc {
                let _ = writeln!(
                    body,
                    "<li><a href=\"#{}\">{}</a></li>",
                    escape_html(id),
                    inline_html(text)
                );
            }
            body.push_str("</ul></nav>\n");
            toc_written = true;
        }
        match b {
            Block::Heading { level, text, id } => {
                let l = (*level).clamp(2, 4);
                let _ = writeln!(
                    body,
                    "<h{l} id=\"{}\">{}</h{l}>",
                    escape_html(id),
                    inline_html(text)
                );
            }
            Block::Paragraph(t) => {
                let _ = writeln!(body, "<p>{}</p>", inline_html(t));
            }
            Block::List(items) => {
                body.push_str("<ul>\n");
                for i in items {
                    let _ = writeln!(body, "<li>{}</li>", inline_html(i));
                }
                body.push_str("</ul>\n");
            }
            Block::Table(t) => {
                body.push_str("<table>\n");
                if let Some(c) = &t.caption {
                    let _ = writeln!(body, "<caption>{}</caption>", inline_html(c));
                }
                body.push_str("<thead><tr>");
                for h in &t.header {
                    let _ = write!(body, "<th>{}</th>", inline_html(h));
                }
                body.push_str("</tr></thead>\n<tbody>\n");
                for (i, r) in t.rows.iter().enumerate() {
                    body.push_str(if t.reference_rows.contains(&i) {
                        "<tr class=\"ref\">"
                    } else {
                        "<tr>"
                    });
                    for c in r {
                        let text = c.chars().any(|ch| ch.is_alphabetic() && ch != 'e');
                        let _ = write!(
                            body,
                            "<td{}>{}</td>",
                            if text { " class=\"text\"" } else { "" },
                            inline_html(c)
                        );
                    }
                    body.push_str("</tr>\n");
                }
                body.push_str("</tbody></table>\n");
            }
            Block::Checks(checks) => {
                body.push_str(
                    "<table class=\"checks\"><thead><tr><th>claim</th><th>verdict</th>\
                     <th>numbers</th></tr></thead><tbody>\n",
                );
                for c in checks {
                    let _ = writeln!(
                        body,
                        "<tr><td>{}</td><td><span class=\"badge {}\">{}</span></td><td>{}</td></tr>",
                        inline_html(&c.claim),
                        if c.holds { "ok" } else { "bad" },
                        verdict(c.holds),
                        inline_html(&c.evidence)
                    );
                }
                body.push_str("</tbody></table>\n");
            }
            Block::Figure(f) => {
                let style = svg_width(&f.svg)
                    .map(|w| format!(" style=\"max-width: {w}px\""))
                    .unwrap_or_default();
                let _ = writeln!(
                    body,
                    "<figure id=\"{}\" aria-label=\"{}\"{style}>\n{}\n<figcaption>{} (files: <a href=\"{}\">{}</a>, \
                     <a href=\"{}\">{}</a>)</figcaption>\n</figure>",
                    escape_html(&f.id),
                    escape_html(&f.alt),
                    strip_xml_prolog(&f.svg),
                    inline_html(&f.caption),
                    escape_html(&f.png_path),
                    escape_html(&f.png_path),
                    escape_html(&f.svg_path),
                    escape_html(&f.svg_path)
                );
            }
            Block::Pre(t) => {
                let _ = writeln!(body, "<pre>{}</pre>", escape_html(t.trim_end()));
            }
            Block::Status { ok, text } => {
                let _ = writeln!(
                    body,
                    "<div class=\"status {}\">{}</div>",
                    if *ok { "ok" } else { "bad" },
                    inline_html(text)
                );
            }
        }
    }
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n\
         <title>{title}</title>\n<style>{CSS}</style>\n</head>\n<body>\n<main>\n<h1>{title}</h1>\n\
         {body}</main>\n</body>\n</html>\n",
        title = escape_html(&doc.title)
    )
}

/// The `width` attribute of the root `<svg>` element, in pixels.
fn svg_width(svg: &str) -> Option<u32> {
    let start = svg.find("<svg")?;
    let tag_end = start + svg[start..].find('>')?;
    let tag = &svg[start..tag_end];
    let w = tag.find(" width=\"")? + " width=\"".len();
    let rest = &tag[w..];
    rest[..rest.find('"')?].trim_end_matches("px").parse().ok()
}

/// Drop an `<?xml ...?>` prolog (not allowed inside HTML).
fn strip_xml_prolog(svg: &str) -> &str {
    let s = svg.trim_start();
    if s.starts_with("<?xml") {
        match s.find("?>") {
            Some(i) => s[i + 2..].trim_start(),
            None => s,
        }
    } else {
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inline_markup() {
        assert_eq!(
            inline_html("a `x<y` **b** & c"),
            "a <code>x&lt;y</code> <strong>b</strong> &amp; c"
        );
        assert_eq!(inline_html("unclosed `tick"), "unclosed `tick");
        assert_eq!(inline_html("**open"), "<strong>open</strong>");
    }

    #[test]
    fn renders_every_block() {
        let doc = Document {
            title: "T <1>".into(),
            blocks: vec![
                Block::Heading {
                    level: 2,
                    text: "Sec".into(),
                    id: "sec".into(),
                },
                Block::Paragraph("p".into()),
                Block::List(vec!["i".into()]),
                Block::Table(Table {
                    caption: Some("cap".into()),
                    header: vec!["a".into(), "b|c".into()],
                    rows: vec![vec!["x".into(), "1.0".into()]],
                    reference_rows: vec![0],
                }),
                Block::Checks(vec![Check {
                    claim: "c".into(),
                    holds: false,
                    evidence: "e".into(),
                }]),
                Block::Figure(FigureRef {
                    id: "f".into(),
                    alt: "fig".into(),
                    caption: "Fig. 1".into(),
                    svg: "<?xml version=\"1.0\"?><svg width=\"640\" height=\"480\"></svg>".into(),
                    png_path: "figures/f.png".into(),
                    svg_path: "figures/f.svg".into(),
                }),
                Block::Pre("m".into()),
                Block::Status {
                    ok: true,
                    text: "ok".into(),
                },
            ],
        };
        let md = to_markdown(&doc);
        assert!(md.contains("| a | b\\|c |"));
        assert!(md.contains("**does not hold**"));
        assert!(md.contains("![fig](figures/f.png)"));
        let html = to_html(&doc);
        assert!(html.contains("<title>T &lt;1&gt;</title>"));
        assert!(html.contains("<svg width=\"640\"") && !html.contains("<?xml"));
        assert!(html.contains("max-width: 640px"));
        assert!(html.contains("href=\"#sec\""));
        assert!(html.contains("badge bad"));
        assert!(html.contains("figures/f.png"));
    }
}
