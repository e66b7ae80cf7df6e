//! A small document model rendered both as Markdown (`index.md`) and as a self-contained HTML page
//! (`index.html`: inline CSS, every SVG inline at the full content width, a table of contents,
//! verdicts as coloured badges, wide tables scrolling sideways, `code` as code), so that the two
//! always say the same thing. Every panel links the CSV of its plotted series.
//!
//! Wall-clock times are the only non-reproducible numbers of the report; they are marked so tools
//! can mask them: table cells of a column headed [`WALL_HEADER`], [`Block::Wall`] lines (Markdown:
//! the line holds [`WALL_TEXT`]; HTML: `<span class="wall">`, cells `<td class="wall">`, and
//! `<figure class="wall">` around an inline chart against wall-clock time, whose file name
//! contains `wall`).

use std::collections::BTreeMap;

/// Header of table columns holding wall-clock seconds.
pub const WALL_HEADER: &str = "wall (s)";
/// Text of every line that states a wall-clock time outside a table.
pub const WALL_TEXT: &str = "wall time";

/// A table cell.
#[derive(Debug, Clone)]
pub struct Cell {
    /// The text.
    pub text: String,
    /// The cell holds a wall-clock time.
    pub wall: bool,
    /// The cell holds verdicts (drawn as badges in HTML).
    pub verdict: bool,
}

impl Cell {
    /// A cell of verdicts (or check results `pass` / `FAIL`).
    pub fn verdict(text: impl Into<String>) -> Cell {
        Cell {
            text: text.into(),
            wall: false,
            verdict: true,
        }
    }
}

impl From<String> for Cell {
    fn from(text: String) -> Cell {
        Cell {
            text,
            wall: false,
            verdict: false,
        }
    }
}

impl From<&str> for Cell {
    fn from(text: &str) -> Cell {
        Cell::from(text.to_string())
    }
}

/// Blocks of a document.
#[derive(Debug, Clone)]
pub enum Block {
    /// Heading of level 1–4 with an anchor id.
    Heading(u8, String, String),
    /// A paragraph.
    Para(String),
    /// A paragraph with a leading bold label.
    Labelled(String, String),
    /// A bulleted list.
    List(Vec<String>),
    /// A table.
    Table {
        /// Column headers.
        header: Vec<String>,
        /// Rows of cells.
        rows: Vec<Vec<Cell>>,
    },
    /// SVG panels (relative paths), each with the CSV of its series beside it.
    Images(Vec<String>),
    /// `label: <seconds> s` (a wall-clock time).
    Wall(String, f64),
}

/// A document.
#[derive(Debug, Clone, Default)]
pub struct Doc {
    /// The blocks, in order.
    pub blocks: Vec<Block>,
}

fn md_cell(s: &str) -> String {
    s.replace('|', "\\|").replace('\n', " ")
}

fn html(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Escaped text with `code` spans as `<code>` (an unpaired backtick stays as it is).
fn html_text(s: &str) -> String {
    let parts: Vec<&str> = s.split('`').collect();
    if parts.len().is_multiple_of(2) {
        return html(s);
    }
    parts
        .iter()
        .enumerate()
        .map(|(k, p)| {
            if k % 2 == 1 {
                format!("<code>{}</code>", html(p))
            } else {
                html(p)
            }
        })
        .collect()
}

/// Verdict words and their badge classes, longest first where one contains another.
const BADGES: [(&str, &str); 7] = [
    ("NOT reproduced", "bad"),
    ("partly reproduced", "partly"),
    ("not testable", "untested"),
    ("no rule", "untested"),
    ("reproduced", "good"),
    ("pass", "good"),
    ("FAIL", "bad"),
];

/// Escaped text with every verdict word as a coloured badge.
fn badges(s: &str) -> String {
    let mut out = String::new();
    let mut rest = s;
    'scan: while let Some(c) = rest.chars().next() {
        for (word, class) in BADGES {
            if let Some(after) = rest.strip_prefix(word) {
                out.push_str(&format!("<span class=\"badge {class}\">{word}</span>"));
                rest = after;
                continue 'scan;
            }
        }
        out.push_str(&html(&c.to_string()));
        rest = &rest[c.len_utf8()..];
    }
    out
}

/// A list item: a verdict sentence (`… → verdict`) gets its verdict as a badge.
fn html_item(s: &str) -> String {
    match s.rsplit_once(" → ") {
        Some((head, v)) => format!("{} → {}", html_text(head), badges(v)),
        None => html_text(s),
    }
}

/// `<svg width="W" height="H" viewBox=…` as a panel scaled to the content width.
fn inline_svg(svg: &str) -> String {
    let body = svg.trim_start_matches(|c| c != '<');
    match body.find(" viewBox=") {
        Some(k) if body.starts_with("<svg") => {
            format!("<svg class=\"plot\" role=\"img\"{}", &body[k..])
        }
        _ => body.to_string(),
    }
}

const CSS: &str = "<style>\n\
body{font-family:sans-serif;max-width:1200px;margin:2em auto;padding:0 1em;line-height:1.45;color:#222}\n\
.scroll{overflow-x:auto;margin:0.8em 0}\n\
table{border-collapse:collapse;font-size:0.88em}\n\
th,td{border:1px solid #ccc;padding:0.25em 0.5em;text-align:left;vertical-align:top}\n\
th{background:#f2f2f2}\ntd.nw{white-space:nowrap}\n\
figure{margin:1em 0;border:1px solid #eee}\nfigcaption{font-size:0.85em;padding:0.2em 0.5em;color:#555}\n\
svg.plot{display:block;width:100%;height:auto}\n\
code{background:#f4f4f4;padding:0 0.2em;border-radius:3px;font-size:0.92em}\n\
.badge{display:inline-block;padding:0 0.45em;border-radius:0.7em;font-size:0.9em;white-space:nowrap;color:#fff}\n\
.badge.good{background:#2c8a2c}.badge.partly{background:#c77c00}.badge.bad{background:#c62828}.badge.untested{background:#777}\n\
nav{background:#fafafa;border:1px solid #ddd;padding:0.5em 1em}\nnav ul ul{font-size:0.9em}\n\
</style>\n";

impl Doc {
    /// Append a block.
    pub fn push(&mut self, b: Block) {
        self.blocks.push(b);
    }

    /// Append a heading of `level` with anchor `id`.
    pub fn heading(&mut self, level: u8, id: &str, text: impl Into<String>) {
        self.push(Block::Heading(level, id.into(), text.into()));
    }

    /// Append a paragraph.
    pub fn para(&mut self, text: impl Into<String>) {
        self.push(Block::Para(text.into()));
    }

    /// Append a paragraph that starts with a bold label.
    pub fn labelled(&mut self, label: impl Into<String>, text: impl Into<String>) {
        self.push(Block::Labelled(label.into(), text.into()));
    }

    /// Append a table.
    pub fn table(&mut self, header: &[&str], rows: Vec<Vec<Cell>>) {
        self.push(Block::Table {
            header: header.iter().map(|s| s.to_string()).collect(),
            rows,
        });
    }

    /// Markdown (GitHub flavour).
    pub fn to_markdown(&self) -> String {
        let mut s = String::new();
        for b in &self.blocks {
            match b {
                Block::Heading(l, _, t) => {
                    s.push_str(&"#".repeat(*l as usize));
                    s.push(' ');
                    s.push_str(t);
                    s.push_str("\n\n");
                }
                Block::Para(t) => {
                    s.push_str(t);
                    s.push_str("\n\n");
                }
                Block::Labelled(l, t) => {
                    s.push_str(&format!("**{l}** {t}\n\n"));
                }
                Block::List(items) => {
                    for i in items {
                        s.push_str(&format!("- {i}\n"));
                    }
                    s.push('\n');
                }
                Block::Table { header, rows } => {
                    s.push_str(&format!(
                        "| {} |\n",
                        header
                            .iter()
                            .map(|h| md_cell(h))
                            .collect::<Vec<_>>()
                            .join(" | ")
                    ));
                    s.push_str(&format!("|{}\n", "---|".repeat(header.len())));
                    for r in rows {
                        s.push_str(&format!(
                            "| {} |\n",
                            r.iter()
                                .map(|c| md_cell(&c.text))
                                .collect::<Vec<_>>()
                                .join(" | ")
                        ));
                    }
                    s.push('\n');
                }
                Block::Images(srcs) => {
                    for src in srcs {
                        let csv = crate::harness::plots::chart::data_file(src);
                        s.push_str(&format!("![{src}]({src})\n[data: {csv}]({csv})\n\n"));
                    }
                }
                Block::Wall(label, secs) => {
                    s.push_str(&format!("{label} ({WALL_TEXT}): {secs:.1} s\n\n"));
                }
            }
        }
        s
    }

    /// A self-contained HTML page: `svgs` holds the text of every panel (by relative path),
    /// drawn inline; a panel missing from it is named, not referenced.
    pub fn to_html(&self, title: &str, svgs: &BTreeMap<String, String>) -> String {
        let mut s = String::new();
        s.push_str("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n");
        s.push_str(&format!("<title>{}</title>\n", html(title)));
        s.push_str(CSS);
        s.push_str("</head>\n<body>\n");
        let mut toc_done = false;
        for b in &self.blocks {
            match b {
                Block::Heading(l, id, t) => {
                    if *l == 2 && !toc_done {
                        self.html_toc(&mut s);
                        toc_done = true;
                    }
                    s.push_str(&format!(
                        "<h{l} id=\"{}\">{}</h{l}>\n",
                        html(id),
                        html_text(t)
                    ));
                }
                Block::Para(t) => s.push_str(&format!("<p>{}</p>\n", html_text(t))),
                Block::Labelled(l, t) => s.push_str(&format!(
                    "<p><strong>{}</strong> {}</p>\n",
                    html_text(l),
                    html_text(t)
                )),
                Block::List(items) => {
                    s.push_str("<ul>\n");
                    for i in items {
                        s.push_str(&format!("<li>{}</li>\n", html_item(i)));
                    }
                    s.push_str("</ul>\n");
                }
                Block::Table { header, rows } => html_table(&mut s, header, rows),
                Block::Images(srcs) => {
                    for src in srcs {
                        let csv = crate::harness::plots::chart::data_file(src);
                        let body = svgs
                            .get(src)
                            .map(|svg| inline_svg(svg))
                            .unwrap_or_else(|| format!("<p>(panel {} not drawn)</p>", html(src)));
                        // A chart against wall-clock time is itself a wall-clock number.
                        let class = if src.contains("wall") {
                            " class=\"wall\""
                        } else {
                            ""
                        };
                        s.push_str(&format!(
                            "<figure{class}>\n{body}\n<figcaption>{} · <a href=\"{}\">data (CSV)</a></figcaption>\n</figure>\n",
                            html(src),
                            html(&csv)
                        ));
                    }
                }
                Block::Wall(label, secs) => s.push_str(&format!(
                    "<p>{} ({WALL_TEXT}): <span class=\"wall\">{secs:.1}</span> s</p>\n",
                    html_text(label)
                )),
            }
        }
        s.push_str("</body>\n</html>\n");
        s
    }

    /// The table of contents: every level-2 heading, with its level-3 headings under it.
    fn html_toc(&self, s: &mut String) {
        s.push_str("<nav><strong>Contents</strong><ul>\n");
        let mut sub: Option<Vec<String>> = None;
        let close = |s: &mut String, sub: Option<Vec<String>>| match sub {
            Some(items) if !items.is_empty() => {
                s.push_str(&format!("<ul>\n{}</ul></li>\n", items.concat()))
            }
            Some(_) => s.push_str("</li>\n"),
            None => {}
        };
        for b in &self.blocks {
            let Block::Heading(l, id, t) = b else {
                continue;
            };
            let link = format!("<a href=\"#{}\">{}</a>", html(id), html_text(t));
            match (l, sub.as_mut()) {
                (2, _) => {
                    close(s, sub.take());
                    s.push_str(&format!("<li>{link}"));
                    sub = Some(Vec::new());
                }
                (3, Some(items)) => items.push(format!("<li>{link}</li>\n")),
                _ => {}
            }
        }
        close(s, sub);
        s.push_str("</ul></nav>\n");
    }
}

/// An HTML table in a sideways-scrolling box; wall-clock cells carry `class="wall"`, short
/// cells (numbers) do not wrap, verdict cells show badges.
fn html_table(s: &mut String, header: &[String], rows: &[Vec<Cell>]) {
    s.push_str("<div class=\"scroll\"><table>\n<tr>");
    for h in header {
        s.push_str(&format!("<th>{}</th>", html_text(h)));
    }
    s.push_str("</tr>\n");
    for r in rows {
        s.push_str("<tr>");
        for c in r {
            let body = if c.verdict {
                badges(&c.text)
            } else {
                html_text(&c.text)
            };
            if c.wall {
                s.push_str(&format!("<td class=\"wall\">{body}</td>"));
            } else if c.text.chars().count() <= 28 {
                s.push_str(&format!("<td class=\"nw\">{body}</td>"));
            } else {
                s.push_str(&format!("<td>{body}</td>"));
            }
        }
        s.push_str("</tr>\n");
    }
    s.push_str("</table></div>\n");
}
