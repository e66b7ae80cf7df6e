//! A small document model rendered both as Markdown (`index.md`) and as a self-contained HTML page
//! (`index.html`, inline CSS, SVGs beside it), so that the two always say the same thing.
//!
//! Wall-clock times are the only non-reproducible numbers of the report; they are marked so tools
//! can mask them: table cells of a column headed [`WALL_HEADER`], [`Block::Wall`] lines (Markdown:
//! the line holds [`WALL_TEXT`]; HTML: `<span class="wall">`, cells `<td class="wall">`).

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
}

impl From<String> for Cell {
    fn from(text: String) -> Cell {
        Cell { text, wall: false }
    }
}

impl From<&str> for Cell {
    fn from(text: &str) -> Cell {
        Cell {
            text: text.into(),
            wall: false,
        }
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
    /// Images (relative paths) shown side by side when they fit.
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
                        s.push_str(&format!("![{src}]({src})\n"));
                    }
                    s.push('\n');
                }
                Block::Wall(label, secs) => {
                    s.push_str(&format!("{label} ({WALL_TEXT}): {secs:.1} s\n\n"));
                }
            }
        }
        s
    }

    /// A self-contained HTML page (the images are files beside it).
    pub fn to_html(&self, title: &str) -> String {
        let mut s = String::new();
        s.push_str("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n");
        s.push_str(&format!("<title>{}</title>\n", html(title)));
        s.push_str(
            "<style>\nbody{font-family:sans-serif;max-width:1200px;margin:2em auto;padding:0 1em;line-height:1.45;color:#222}\n\
             table{border-collapse:collapse;margin:0.8em 0;font-size:0.88em}\n\
             th,td{border:1px solid #ccc;padding:0.25em 0.5em;text-align:left;vertical-align:top}\n\
             th{background:#f2f2f2}\nimg{max-width:100%;border:1px solid #eee;margin:0.3em}\n\
             .imgs{display:flex;flex-wrap:wrap;gap:0.5em}\n.imgs img{max-width:48%}\n\
             nav{background:#fafafa;border:1px solid #ddd;padding:0.5em 1em}\n</style>\n</head>\n<body>\n",
        );
        let toc: Vec<(String, String)> = self
            .blocks
            .iter()
            .filter_map(|b| match b {
                Block::Heading(2, id, t) => Some((id.clone(), t.clone())),
                _ => None,
            })
            .collect();
        let mut toc_done = false;
        for b in &self.blocks {
            match b {
                Block::Heading(l, id, t) => {
                    if *l == 2 && !toc_done {
                        s.push_str("<nav><strong>Contents</strong><ul>\n");
                        for (id, t) in &toc {
                            s.push_str(&format!(
                                "<li><a href=\"#{}\">{}</a></li>\n",
                                html(id),
                                html(t)
                            ));
                        }
                        s.push_str("</ul></nav>\n");
                        toc_done = true;
                    }
                    s.push_str(&format!("<h{l} id=\"{}\">{}</h{l}>\n", html(id), html(t)));
                }
                Block::Para(t) => s.push_str(&format!("<p>{}</p>\n", html(t))),
                Block::Labelled(l, t) => s.push_str(&format!(
                    "<p><strong>{}</strong> {}</p>\n",
                    html(l),
                    html(t)
                )),
                Block::List(items) => {
                    s.push_str("<ul>\n");
                    for i in items {
                        s.push_str(&format!("<li>{}</li>\n", html(i)));
                    }
                    s.push_str("</ul>\n");
                }
                Block::Table { header, rows } => html_table(&mut s, header, rows),
                Block::Images(srcs) => {
                    s.push_str("<div class=\"imgs\">\n");
                    for src in srcs {
                        s.push_str(&format!(
                            "<a href=\"{0}\"><img src=\"{0}\" alt=\"{0}\" loading=\"lazy\"></a>\n",
                            html(src)
                        ));
                    }
                    s.push_str("</div>\n");
                }
                Block::Wall(label, secs) => s.push_str(&format!(
                    "<p>{} ({WALL_TEXT}): <span class=\"wall\">{secs:.1}</span> s</p>\n",
                    html(label)
                )),
            }
        }
        s.push_str("</body>\n</html>\n");
        s
    }
}

/// An HTML table; wall-clock cells carry `class="wall"`.
fn html_table(s: &mut String, header: &[String], rows: &[Vec<Cell>]) {
    s.push_str("<table>\n<tr>");
    for h in header {
        s.push_str(&format!("<th>{}</th>", html(h)));
    }
    s.push_str("</tr>\n");
    for r in rows {
        s.push_str("<tr>");
        for c in r {
            if c.wall {
                s.push_str(&format!("<td class=\"wall\">{}</td>", html(&c.text)));
            } else {
                s.push_str(&format!("<td>{}</td>", html(&c.text)));
            }
        }
        s.push_str("</tr>\n");
    }
    s.push_str("</table>\n");
}
