//! Run reports: one document model rendered as Markdown and as a single-file HTML
//! page (inline CSS, SVG plots embedded inline: no external assets), with the
//! sections a reviewer needs to trust a result: the inputs echoed verbatim, the
//! assumptions, and the data files used with their size, SHA-256 and first line.
//!
//! Text in a block is inline Markdown (the CommonMark subset apsis writes: backslash
//! escapes, code spans, `**strong**`, `*emphasis*`, `[text](link)`): the Markdown file
//! carries it as it is, the HTML page renders it ([`inline_html`]), the terminal text
//! drops the marks. Raw text (a file's first line, a path) goes in through
//! [`escape_inline`]. A report opens with a summary box (status, fuel, margin, the
//! answer to the command's question), and the page keeps every table inside its
//! column: a wide one scrolls in its own box, numbers are right-aligned and dates,
//! numbers and file names never wrap.
//!
//! SHA-256 is implemented here from FIPS 180-4 (section 6.2; the same algorithm as
//! FIPS 180-2) so the crate needs no hashing dependency; the tests check the
//! standard's examples.

use std::fmt::Write as _;
use std::io::Read as _;
use std::path::Path;

use crate::{ApsisError, Result};

// ---------------------------------------------------------------------------
// SHA-256 (FIPS 180-4)
// ---------------------------------------------------------------------------

/// Round constants: the first 32 bits of the fractional parts of the cube roots
/// of the first 64 primes (FIPS 180-4 section 4.2.2).
const K: [u32; 64] = [
    0x428a2f98, 0x71374491, 0xb5c0fbcf, 0xe9b5dba5, 0x3956c25b, 0x59f111f1, 0x923f82a4, 0xab1c5ed5,
    0xd807aa98, 0x12835b01, 0x243185be, 0x550c7dc3, 0x72be5d74, 0x80deb1fe, 0x9bdc06a7, 0xc19bf174,
    0xe49b69c1, 0xefbe4786, 0x0fc19dc6, 0x240ca1cc, 0x2de92c6f, 0x4a7484aa, 0x5cb0a9dc, 0x76f988da,
    0x983e5152, 0xa831c66d, 0xb00327c8, 0xbf597fc7, 0xc6e00bf3, 0xd5a79147, 0x06ca6351, 0x14292967,
    0x27b70a85, 0x2e1b2138, 0x4d2c6dfc, 0x53380d13, 0x650a7354, 0x766a0abb, 0x81c2c92e, 0x92722c85,
    0xa2bfe8a1, 0xa81a664b, 0xc24b8b70, 0xc76c51a3, 0xd192e819, 0xd6990624, 0xf40e3585, 0x106aa070,
    0x19a4c116, 0x1e376c08, 0x2748774c, 0x34b0bcb5, 0x391c0cb3, 0x4ed8aa4a, 0x5b9cca4f, 0x682e6ff3,
    0x748f82ee, 0x78a5636f, 0x84c87814, 0x8cc70208, 0x90befffa, 0xa4506ceb, 0xbef9a3f7, 0xc67178f2,
];

/// Initial hash: the first 32 bits of the fractional parts of the square roots of
/// the first 8 primes (section 5.3.3).
const H0: [u32; 8] = [
    0x6a09e667, 0xbb67ae85, 0x3c6ef372, 0xa54ff53a, 0x510e527f, 0x9b05688c, 0x1f83d9ab, 0x5be0cd19,
];

/// Incremental SHA-256.
#[derive(Debug, Clone)]
pub struct Sha256 {
    state: [u32; 8],
    block: [u8; 64],
    filled: usize,
    length_bytes: u64,
}

impl Default for Sha256 {
    fn default() -> Self {
        Self {
            state: H0,
            block: [0; 64],
            filled: 0,
            length_bytes: 0,
        }
    }
}

impl Sha256 {
    /// Feed bytes.
    pub fn update(&mut self, mut data: &[u8]) {
        self.length_bytes = self.length_bytes.wrapping_add(data.len() as u64);
        while !data.is_empty() {
            let take = (64 - self.filled).min(data.len());
            self.block[self.filled..self.filled + take].copy_from_slice(&data[..take]);
            self.filled += take;
            data = &data[take..];
            if self.filled == 64 {
                compress(&mut self.state, &self.block);
                self.filled = 0;
            }
        }
    }

    /// Pad (a 1 bit, zeros, the 64-bit big-endian bit length) and return the digest.
    pub fn finalize(mut self) -> [u8; 32] {
        let bit_length = self.length_bytes.wrapping_mul(8);
        self.update(&[0x80]);
        while self.filled != 56 {
            self.update(&[0]);
        }
        self.update(&bit_length.to_be_bytes());
        let mut out = [0u8; 32];
        for (chunk, word) in out.chunks_exact_mut(4).zip(self.state) {
            chunk.copy_from_slice(&word.to_be_bytes());
        }
        out
    }
}

/// The SHA-256 compression function on one 512-bit block (section 6.2.2).
fn compress(state: &mut [u32; 8], block: &[u8; 64]) {
    let mut w = [0u32; 64];
    for (t, chunk) in block.chunks_exact(4).enumerate() {
        w[t] = u32::from_be_bytes([chunk[0], chunk[1], chunk[2], chunk[3]]);
    }
    for t in 16..64 {
        let s0 = w[t - 15].rotate_right(7) ^ w[t - 15].rotate_right(18) ^ (w[t - 15] >> 3);
        let s1 = w[t - 2].rotate_right(17) ^ w[t - 2].rotate_right(19) ^ (w[t - 2] >> 10);
        w[t] = w[t - 16]
            .wrapping_add(s0)
            .wrapping_add(w[t - 7])
            .wrapping_add(s1);
    }
    let [mut a, mut b, mut c, mut d, mut e, mut f, mut g, mut h] = *state;
    for t in 0..64 {
        let big_s1 = e.rotate_right(6) ^ e.rotate_right(11) ^ e.rotate_right(25);
        let ch = (e & f) ^ (!e & g);
        let t1 = h
            .wrapping_add(big_s1)
            .wrapping_add(ch)
            .wrapping_add(K[t])
            .wrapping_add(w[t]);
        let big_s0 = a.rotate_right(2) ^ a.rotate_right(13) ^ a.rotate_right(22);
        let maj = (a & b) ^ (a & c) ^ (b & c);
        let t2 = big_s0.wrapping_add(maj);
        (h, g, f, e, d, c, b, a) = (g, f, e, d.wrapping_add(t1), c, b, a, t1.wrapping_add(t2));
    }
    for (s, v) in state.iter_mut().zip([a, b, c, d, e, f, g, h]) {
        *s = s.wrapping_add(v);
    }
}

/// SHA-256 of `data`, lower-case hexadecimal.
pub fn sha256_hex(data: &[u8]) -> String {
    let mut hasher = Sha256::default();
    hasher.update(data);
    hex(&hasher.finalize())
}

fn hex(bytes: &[u8]) -> String {
    bytes
        .iter()
        .fold(String::with_capacity(2 * bytes.len()), |mut s, b| {
            let _ = write!(s, "{b:02x}");
            s
        })
}

// ---------------------------------------------------------------------------
// Data files
// ---------------------------------------------------------------------------

/// A data file a run used, as listed in the report.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DataFile {
    /// Path as given.
    pub path: String,
    /// Size, bytes.
    pub size_bytes: u64,
    /// SHA-256 of the contents, hexadecimal.
    pub sha256: String,
    /// First line (the header of most data formats), trimmed, at most 120 characters.
    pub first_line: String,
}

/// Size, SHA-256 and first line of a file (streamed: large files are fine).
pub fn describe_data_file(path: &Path) -> Result<DataFile> {
    // Embedded default files are described as they are read (`files::paths::read_bytes`).
    let mut file = std::io::Cursor::new(
        crate::files::paths::read_bytes(path).map_err(|e| ApsisError::io(path, e))?,
    );
    let mut hasher = Sha256::default();
    let mut buffer = vec![0u8; 1 << 16];
    let mut head = Vec::new();
    let mut size_bytes = 0u64;
    loop {
        let n = file
            .read(&mut buffer)
            .map_err(|e| ApsisError::io(path, e))?;
        if n == 0 {
            break;
        }
        if head.len() < 4096 {
            head.extend_from_slice(&buffer[..n.min(4096 - head.len())]);
        }
        hasher.update(&buffer[..n]);
        size_bytes += n as u64;
    }
    let first_line: String = String::from_utf8_lossy(&head)
        .lines()
        .next()
        .unwrap_or("")
        .trim()
        .chars()
        .take(120)
        .collect();
    Ok(DataFile {
        path: path.display().to_string(),
        size_bytes,
        sha256: hex(&hasher.finalize()),
        first_line,
    })
}

// ---------------------------------------------------------------------------
// Document model
// ---------------------------------------------------------------------------

/// One piece of a report.
#[derive(Debug, Clone, PartialEq)]
pub enum Block {
    /// Heading of level 1 to 6.
    Heading { level: u8, text: String },
    /// A paragraph of plain text.
    Paragraph(String),
    /// A bulleted list.
    List(Vec<String>),
    /// A table: header and rows of equal width.
    Table {
        header: Vec<String>,
        rows: Vec<Vec<String>>,
    },
    /// Preformatted text (`language` is a hint: `toml`, `text`...).
    Code { language: String, text: String },
    /// A figure: Markdown links to `file_name` (written next to the report), HTML
    /// embeds `svg` inline.
    Image {
        alt: String,
        file_name: String,
        svg: String,
    },
    /// The box at the top of a report: (label, value) pairs, value in inline Markdown.
    Summary(Vec<(String, String)>),
}

/// A report: a title and blocks, rendered to Markdown or HTML.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Report {
    /// Title (the level-1 heading and the HTML `<title>`).
    pub title: String,
    /// Content in order.
    pub blocks: Vec<Block>,
}

impl Report {
    /// An empty report.
    pub fn new(title: &str) -> Self {
        Self {
            title: title.into(),
            blocks: Vec::new(),
        }
    }

    /// Add a heading (level clamped to 2..=6: level 1 is the title).
    pub fn heading(&mut self, level: u8, text: &str) -> &mut Self {
        self.blocks.push(Block::Heading {
            level: level.clamp(2, 6),
            text: text.into(),
        });
        self
    }

    /// Add a paragraph.
    pub fn paragraph(&mut self, text: &str) -> &mut Self {
        self.blocks.push(Block::Paragraph(text.into()));
        self
    }

    /// Add a bulleted list.
    pub fn list<S: AsRef<str>>(&mut self, items: &[S]) -> &mut Self {
        self.blocks.push(Block::List(
            items.iter().map(|s| s.as_ref().to_string()).collect(),
        ));
        self
    }

    /// Add a table; every row must have the header's width.
    pub fn table<S: AsRef<str>>(
        &mut self,
        header: &[S],
        rows: &[Vec<String>],
    ) -> Result<&mut Self> {
        let header: Vec<String> = header.iter().map(|s| s.as_ref().to_string()).collect();
        if header.is_empty() {
            return Err(ApsisError::invalid(
                "report table",
                "header",
                "[]",
                "needs at least one column",
            ));
        }
        if let Some((i, row)) = rows
            .iter()
            .enumerate()
            .find(|(_, r)| r.len() != header.len())
        {
            return Err(ApsisError::invalid(
                "report table",
                format!("rows[{i}]"),
                format!("{} cells", row.len()),
                format!("every row needs {} cells, like the header", header.len()),
            ));
        }
        self.blocks.push(Block::Table {
            header,
            rows: rows.to_vec(),
        });
        Ok(self)
    }

    /// Add a code block.
    pub fn code(&mut self, language: &str, text: &str) -> &mut Self {
        self.blocks.push(Block::Code {
            language: language.into(),
            text: text.into(),
        });
        self
    }

    /// Put the summary box at the top of the report (before every other block; a
    /// second call replaces the first box). Values are inline Markdown.
    pub fn summary<S: AsRef<str>>(&mut self, items: &[(S, String)]) -> &mut Self {
        self.blocks.retain(|b| !matches!(b, Block::Summary(_)));
        self.blocks.insert(
            0,
            Block::Summary(
                items
                    .iter()
                    .map(|(k, v)| (k.as_ref().to_string(), v.clone()))
                    .collect(),
            ),
        );
        self
    }

    /// Add a figure (an SVG document, e.g. from [`crate::report::plot`]).
    pub fn image(&mut self, alt: &str, file_name: &str, svg: &str) -> &mut Self {
        self.blocks.push(Block::Image {
            alt: alt.into(),
            file_name: file_name.into(),
            svg: svg.into(),
        });
        self
    }

    /// Append the blocks of a Markdown document of the subset apsis writes (ATX
    /// headings, pipe tables, `-` lists, fenced code, paragraphs). Image links are
    /// dropped: plots are embedded with [`Self::image`]. A level-1 heading becomes level 2.
    pub fn markdown_section(&mut self, markdown: &str) -> &mut Self {
        let lines: Vec<&str> = markdown.lines().collect();
        let mut i = 0;
        let mut para: Vec<String> = Vec::new();
        let flush = |r: &mut Self, para: &mut Vec<String>| {
            if !para.is_empty() {
                r.paragraph(&para.join(" "));
                para.clear();
            }
        };
        while i < lines.len() {
            let line = lines[i].trim_end();
            let t = line.trim_start();
            if t.is_empty() {
                flush(self, &mut para);
                i += 1;
            } else if let Some(rest) = t.strip_prefix("```") {
                flush(self, &mut para);
                let language = rest.trim().to_string();
                let mut body = Vec::new();
                i += 1;
                while i < lines.len() && !lines[i].trim_start().starts_with("```") {
                    body.push(lines[i]);
                    i += 1;
                }
                i += 1;
                self.code(&language, &body.join("\n"));
            } else if t.starts_with('#') {
                flush(self, &mut para);
                let level = t.chars().take_while(|c| *c == '#').count();
                self.heading((level as u8).max(2), t[level..].trim());
                i += 1;
            } else if t.starts_with('|') {
                flush(self, &mut para);
                let cells = |l: &str| -> Vec<String> { split_row(l) };
                let header = cells(t);
                let mut rows = Vec::new();
                i += 1;
                while i < lines.len() && lines[i].trim_start().starts_with('|') {
                    let row = cells(lines[i]);
                    let is_rule = row
                        .iter()
                        .all(|c| !c.is_empty() && c.chars().all(|ch| ch == '-' || ch == ':'));
                    if !is_rule {
                        let mut row = row;
                        row.resize(header.len(), String::new());
                        rows.push(row);
                    }
                    i += 1;
                }
                if self.table(&header, &rows).is_err() {
                    self.code("", &header.join(" | "));
                }
            } else if t.starts_with("- ") || t.starts_with("* ") {
                flush(self, &mut para);
                let mut items = Vec::new();
                while i < lines.len() {
                    let l = lines[i].trim_start();
                    if let Some(item) = l.strip_prefix("- ").or_else(|| l.strip_prefix("* ")) {
                        items.push(item.to_string());
                    } else if !l.is_empty() && lines[i].starts_with("  ") && !items.is_empty() {
                        let last = items.len() - 1;
                        items[last] = format!("{} {}", items[last], l);
                    } else {
                        break;
                    }
                    i += 1;
                }
                self.list(&items);
            } else if t.starts_with("![") {
                flush(self, &mut para);
                i += 1;
            } else {
                para.push(t.to_string());
                i += 1;
            }
        }
        flush(self, &mut para);
        self
    }

    /// The "Inputs echoed" section: the problem file, verbatim.
    pub fn inputs_echoed(&mut self, source_name: &str, text: &str) -> &mut Self {
        self.heading(2, "Inputs echoed");
        self.paragraph(&format!("{}, verbatim:", code_span(source_name)));
        let language = if source_name.ends_with(".toml") {
            "toml"
        } else {
            "text"
        };
        self.code(language, text)
    }

    /// The "Assumptions" section.
    pub fn assumptions<S: AsRef<str>>(&mut self, items: &[S]) -> &mut Self {
        self.heading(2, "Assumptions");
        self.list(items)
    }

    /// The "Data files used" section: path, size, SHA-256, first line.
    pub fn data_files(&mut self, files: &[DataFile]) -> &mut Self {
        self.heading(2, "Data files used");
        let rows: Vec<Vec<String>> = files
            .iter()
            .map(|f| {
                // Path and first line are the file's own text: code, shown as it is.
                vec![
                    code_span(&f.path),
                    f.size_bytes.to_string(),
                    f.sha256.clone(),
                    code_span(&f.first_line),
                ]
            })
            .collect();
        // Four cells in the header and in every row by construction.
        let header = ["path", "size (bytes)", "SHA-256", "first line"];
        self.blocks.push(Block::Table {
            header: header.iter().map(|h| h.to_string()).collect(),
            rows,
        });
        self
    }

    /// Markdown (CommonMark with GitHub tables).
    pub fn to_markdown(&self) -> String {
        let mut s = format!("# {}\n", md_inline(&self.title));
        for block in &self.blocks {
            s.push('\n');
            match block {
                Block::Heading { level, text } => {
                    let _ = writeln!(s, "{} {}", "#".repeat(usize::from(*level)), one_line(text));
                }
                Block::Paragraph(text) => {
                    let _ = writeln!(s, "{}", one_line(text));
                }
                Block::List(items) => {
                    for item in items {
                        let _ = writeln!(s, "- {}", one_line(item));
                    }
                }
                Block::Summary(items) => {
                    for (label, value) in items {
                        let _ = writeln!(s, "- **{}:** {}", md_inline(label), one_line(value));
                    }
                }
                Block::Table { header, rows } => {
                    let cells =
                        |r: &[String]| r.iter().map(|c| md_cell(c)).collect::<Vec<_>>().join(" | ");
                    let _ = writeln!(s, "| {} |", cells(header));
                    let _ = writeln!(s, "|{}|", vec!["---"; header.len()].join("|"));
                    for row in rows {
                        let _ = writeln!(s, "| {} |", cells(row));
                    }
                }
                Block::Code { language, text } => {
                    // A fence longer than any backtick run inside the text.
                    let longest = longest_run(text, '`');
                    let fence = "`".repeat(longest.max(2) + 1);
                    let _ = writeln!(
                        s,
                        "{fence}{language}\n{}\n{fence}",
                        text.trim_end_matches('\n')
                    );
                }
                Block::Image { alt, file_name, .. } => {
                    let _ = writeln!(
                        s,
                        "![{}]({})",
                        md_inline(&plain(alt)),
                        file_name.replace(' ', "%20")
                    );
                }
            }
        }
        s
    }

    /// Plain text for a terminal: the title and headings underlined, paragraphs and
    /// list items wrapped at 100 columns, tables in aligned columns (numbers
    /// right-aligned), code indented, figures by file name.
    pub fn to_text(&self) -> String {
        const WIDTH: usize = 100;
        let mut s = String::new();
        let underline = |s: &mut String, text: &str, c: char| {
            let text = plain(text);
            let _ = writeln!(s, "{text}\n{}", c.to_string().repeat(text.chars().count()));
        };
        if !self.title.is_empty() {
            underline(&mut s, &self.title, '=');
        }
        for (i, block) in self.blocks.iter().enumerate() {
            if i > 0 || !self.title.is_empty() {
                s.push('\n');
            }
            match block {
                Block::Heading { level, text } => {
                    underline(&mut s, text, if *level <= 2 { '=' } else { '-' })
                }
                Block::Paragraph(text) => s.push_str(&wrap(&plain(text), WIDTH, "", "")),
                Block::Summary(items) => {
                    for (label, value) in items {
                        s.push_str(&wrap(
                            &format!("{}: {}", plain(label), plain(value)),
                            WIDTH,
                            "",
                            "    ",
                        ));
                    }
                }
                Block::List(items) => {
                    for item in items {
                        s.push_str(&wrap(&plain(item), WIDTH, "  - ", "    "));
                    }
                }
                Block::Table { header, rows } => {
                    let table: Vec<Vec<String>> = std::iter::once(header)
                        .chain(rows)
                        .map(|r| r.iter().map(|c| plain(c)).collect())
                        .collect();
                    let widths: Vec<usize> = (0..header.len())
                        .map(|j| {
                            table
                                .iter()
                                .map(|r| r.get(j).map_or(0, |c| c.chars().count()))
                                .max()
                                .unwrap_or(0)
                        })
                        .collect();
                    for (k, row) in table.iter().enumerate() {
                        let cells: Vec<String> = row
                            .iter()
                            .zip(&widths)
                            .map(|(c, w)| {
                                if k > 0 && is_numeric_cell(c) {
                                    format!("{c:>w$}")
                                } else {
                                    format!("{c:<w$}")
                                }
                            })
                            .collect();
                        let _ = writeln!(s, "{}", cells.join("  ").trim_end());
                        if k == 0 {
                            let rule: Vec<String> = widths.iter().map(|w| "-".repeat(*w)).collect();
                            let _ = writeln!(s, "{}", rule.join("  "));
                        }
                    }
                }
                Block::Code { text, .. } => {
                    for line in text.trim_end_matches('\n').lines() {
                        let _ = writeln!(s, "    {line}");
                    }
                }
                Block::Image { alt, file_name, .. } => {
                    let _ = writeln!(s, "[plot: {} ({file_name})]", plain(alt));
                }
            }
        }
        s
    }

    /// A single self-contained HTML page.
    pub fn to_html(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">"
        );
        let _ = writeln!(
            s,
            "<title>{}</title>\n<style>{CSS}</style>\n</head>\n<body>",
            html_escape(&self.title)
        );
        let _ = writeln!(s, "<h1>{}</h1>", html_escape(&self.title));
        for block in &self.blocks {
            match block {
                Block::Heading { level, text } => {
                    let _ = writeln!(s, "<h{level}>{}</h{level}>", inline_html(text));
                }
                Block::Paragraph(text) => {
                    let _ = writeln!(s, "<p>{}</p>", inline_html(text));
                }
                Block::List(items) => {
                    let _ = writeln!(s, "<ul>");
                    for item in items {
                        let _ = writeln!(s, "<li>{}</li>", inline_html(item));
                    }
                    let _ = writeln!(s, "</ul>");
                }
                Block::Summary(items) => {
                    let _ = writeln!(
                        s,
                        "<section class=\"summary\" aria-label=\"Summary\">\n<dl>"
                    );
                    for (label, value) in items {
                        let _ = writeln!(
                            s,
                            "<dt>{}</dt><dd>{}</dd>",
                            html_escape(label),
                            inline_html(value)
                        );
                    }
                    let _ = writeln!(s, "</dl>\n</section>");
                }
                Block::Table { header, rows } => table_html(&mut s, header, rows),
                Block::Code { language, text } => {
                    let _ = writeln!(
                        s,
                        "<pre><code class=\"language-{}\">{}</code></pre>",
                        html_escape(language),
                        html_escape(text.trim_end_matches('\n'))
                    );
                }
                Block::Image { alt, svg, .. } => {
                    let _ = writeln!(
                        s,
                        "<figure>\n{}\n<figcaption>{}</figcaption>\n</figure>",
                        inline_svg(svg),
                        inline_html(alt)
                    );
                }
            }
        }
        let _ = writeln!(s, "</body>\n</html>");
        s
    }

    /// Write `<stem>.md`, `<stem>.html` and every figure's SVG file into `dir`,
    /// each atomically (see [`crate::files::atomic`]).
    pub fn write(&self, dir: &Path, stem: &str) -> Result<()> {
        for block in &self.blocks {
            if let Block::Image { file_name, svg, .. } = block {
                let name = Path::new(file_name);
                if name.components().count() != 1 {
                    return Err(ApsisError::invalid(
                        "report",
                        "image.file_name",
                        file_name,
                        "must be a plain file name (written next to the report)",
                    ));
                }
                crate::files::atomic::write_atomic_str(&dir.join(name), svg)?;
            }
        }
        crate::files::atomic::write_atomic_str(
            &dir.join(format!("{stem}.md")),
            &self.to_markdown(),
        )?;
        crate::files::atomic::write_atomic_str(&dir.join(format!("{stem}.html")), &self.to_html())
    }
}

/// The Markdown summary of a command laid out for a terminal (`--format text`):
/// headings underlined, tables in aligned columns, paragraphs wrapped, inline markup
/// removed.
pub fn text_from_markdown(markdown: &str) -> String {
    let mut r = Report::default();
    r.markdown_section(markdown);
    r.to_text()
}

/// The first table of a Markdown summary as CSV (RFC 4180 quoting), for `--format csv`
/// of a command whose main product is that table.
pub fn first_table_csv(markdown: &str) -> Option<String> {
    let mut r = Report::default();
    r.markdown_section(markdown);
    r.blocks.iter().find_map(|b| match b {
        Block::Table { header, rows } => {
            let mut s = String::new();
            for row in std::iter::once(header).chain(rows) {
                let cells: Vec<String> = row.iter().map(|c| csv_cell(&plain(c))).collect();
                let _ = writeln!(s, "{}", cells.join(","));
            }
            Some(s)
        }
        _ => None,
    })
}

/// One CSV field: quoted when it holds a comma, a quote or a line break.
fn csv_cell(text: &str) -> String {
    if text.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_string()
    }
}

/// Inline Markdown as plain text: emphasis and code marks and escapes removed.
fn plain(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut chars = text.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '\\' => {
                if let Some(next) = chars.next() {
                    out.push(next);
                }
            }
            '*' | '`' => {}
            _ => out.push(c),
        }
    }
    out
}

/// `text` wrapped at `width` columns, continuation lines indented by `indent`.
fn wrap(text: &str, width: usize, first: &str, indent: &str) -> String {
    let mut out = String::new();
    let mut line = first.to_string();
    let mut empty = true;
    for word in text.split_whitespace() {
        if !empty && line.chars().count() + 1 + word.chars().count() > width {
            out.push_str(line.trim_end());
            out.push('\n');
            line = indent.to_string();
            empty = true;
        }
        if !empty {
            line.push(' ');
        }
        line.push_str(word);
        empty = false;
    }
    out.push_str(line.trim_end());
    out.push('\n');
    out
}

/// The "Status:" line of a Markdown summary: the status in bold, then the sentence
/// that explains it, without repeating the status when the sentence starts with it
/// ("Status: **converged** in 20 iterations: ...").
pub fn status_line(status: &str, sentence: &str) -> String {
    match sentence.strip_prefix(status) {
        Some(rest) => format!("Status: **{status}**{rest}"),
        None => format!("Status: **{status}**. {sentence}"),
    }
}

/// A small stylesheet: a readable column; the summary box; tables that scroll inside
/// their own box when wider than the column, numbers right-aligned in tabular figures;
/// long words (paths, hashes) broken rather than pushing the column wider.
const CSS: &str = "body{font-family:system-ui,sans-serif;max-width:70rem;margin:2rem auto;padding:0 1rem;\
line-height:1.45;color:#1a1a1a}p,li,dd,figcaption,h1,h2,h3{overflow-wrap:anywhere}\
.summary{border:2px solid #3a6ea5;border-radius:6px;background:#f2f6fb;padding:.6rem 1rem;margin:1rem 0 1.5rem}\
.summary dl{display:grid;grid-template-columns:max-content minmax(0,1fr);gap:.25rem 1.2rem;margin:0}\
.summary dt{font-weight:600}.summary dd{margin:0}\
.table-box{max-width:100%;overflow-x:auto;margin:1rem 0}table{border-collapse:collapse}\
th,td{border:1px solid #bbb;padding:.2rem .5rem;font-size:.92rem;text-align:left;vertical-align:top;\
font-variant-numeric:tabular-nums}th{background:#eef}th.num,td.num{text-align:right;white-space:nowrap}\
td.nowrap{white-space:nowrap}code{background:#f0f0f0;padding:0 .15em;border-radius:3px}\
pre{background:#f4f4f4;padding:.75rem;overflow-x:auto}pre code{background:none;padding:0}\
figure{margin:1rem 0}figure svg{max-width:100%;height:auto}figcaption{color:#555;font-size:.9rem}";

fn html_escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        push_html(&mut out, c);
    }
    out
}

/// The `<svg>` element of an SVG document, without any XML declaration or
/// doctype (which are not allowed inside HTML).
fn inline_svg(svg: &str) -> &str {
    svg.find("<svg")
        .map_or(svg, |start| svg[start..].trim_end())
}

/// Markdown inline text: characters that would start markup are escaped.
fn md_inline(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.replace(['\n', '\r'], " ").chars() {
        if matches!(
            c,
            '\\' | '*' | '_' | '`' | '[' | ']' | '<' | '>' | '#' | '|'
        ) {
            out.push('\\');
        }
        out.push(c);
    }
    out
}

/// A table cell: the inline Markdown on one line, with any pipe not yet escaped
/// escaped (a bare pipe would end the cell).
fn md_cell(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut escaped = false;
    for c in one_line(text).chars() {
        if c == '|' && !escaped {
            out.push('\\');
        }
        escaped = c == '\\' && !escaped;
        out.push(c);
    }
    out
}

/// The cells of a pipe-table row, split at pipes that are not escaped (`\\|`).
fn split_row(line: &str) -> Vec<String> {
    let t = line.trim();
    let t = t.strip_prefix('|').unwrap_or(t);
    let t = if t.ends_with('|') && !t.ends_with("\\|") {
        &t[..t.len() - 1]
    } else {
        t
    };
    let mut cells = vec![String::new()];
    let mut escaped = false;
    for c in t.chars() {
        if c == '|' && !escaped {
            cells.push(String::new());
        } else if let Some(last) = cells.last_mut() {
            last.push(c);
        }
        escaped = c == '\\' && !escaped;
    }
    cells.into_iter().map(|c| c.trim().to_string()).collect()
}

/// Inline Markdown on one line (a line break would end the paragraph or the row).
fn one_line(text: &str) -> String {
    text.replace(['\n', '\r'], " ")
}

/// `text` as an inline Markdown code span: fenced by one more backtick than its
/// longest run, padded by a space when it starts or ends with one (CommonMark 6.1).
pub fn code_span(text: &str) -> String {
    if text.is_empty() {
        return String::new();
    }
    let fence = "`".repeat(longest_run(text, '`') + 1);
    if text.starts_with('`') || text.ends_with('`') {
        format!("{fence} {text} {fence}")
    } else {
        format!("{fence}{text}{fence}")
    }
}

/// Raw text as inline Markdown that reads back as the same text: every character
/// that could start markup is escaped (for file names, first lines, titles).
pub fn escape_inline(text: &str) -> String {
    md_inline(text)
}

/// Inline Markdown as HTML: backslash escapes, code spans (CommonMark 6.1: a run of
/// n backticks closed by the next run of exactly n), `**strong**`, `*emphasis*` (a
/// delimiter that opens before a non-space and closes after one) and `[text](link)`;
/// anything else is text, HTML-escaped. A delimiter without its partner stays text.
pub fn inline_html(markdown: &str) -> String {
    let chars: Vec<char> = markdown.chars().collect();
    let mut out = String::with_capacity(markdown.len() + 16);
    inline_into(&chars, &mut out);
    out
}

fn inline_into(c: &[char], out: &mut String) {
    let mut i = 0;
    while i < c.len() {
        match c[i] {
            '\\' if c.get(i + 1).is_some_and(|n| n.is_ascii_punctuation()) => {
                push_html(out, c[i + 1]);
                i += 2;
            }
            '`' => {
                let n = run_length(c, i, '`');
                match find_backtick_run(c, i + n, n) {
                    Some(end) => {
                        let code: String = c[i + n..end].iter().collect();
                        // One space on each side is padding (CommonMark 6.1).
                        let code = match code.strip_prefix(' ').and_then(|t| t.strip_suffix(' ')) {
                            Some(t) if !t.trim().is_empty() => t.to_string(),
                            _ => code,
                        };
                        let _ = write!(out, "<code>{}</code>", html_escape(&code));
                        i = end + n;
                    }
                    None => {
                        out.push_str(&"`".repeat(n));
                        i += n;
                    }
                }
            }
            '*' => {
                let n = run_length(c, i, '*').min(2);
                let opens = c.get(i + n).is_some_and(|next| !next.is_whitespace());
                match opens.then(|| find_closing_stars(c, i + n, n)).flatten() {
                    Some(end) => {
                        let tag = if n == 2 { "strong" } else { "em" };
                        let _ = write!(out, "<{tag}>");
                        inline_into(&c[i + n..end], out);
                        let _ = write!(out, "</{tag}>");
                        i = end + n;
                    }
                    None => {
                        out.push_str(&"*".repeat(n));
                        i += n;
                    }
                }
            }
            '[' => match link_at(c, i) {
                Some((text_end, url_end)) => {
                    let url: String = c[text_end + 2..url_end].iter().collect();
                    let _ = write!(out, "<a href=\"{}\">", html_escape(&url));
                    inline_into(&c[i + 1..text_end], out);
                    out.push_str("</a>");
                    i = url_end + 1;
                }
                None => {
                    out.push('[');
                    i += 1;
                }
            },
            ch => {
                push_html(out, ch);
                i += 1;
            }
        }
    }
}

fn run_length(c: &[char], start: usize, ch: char) -> usize {
    c[start..].iter().take_while(|x| **x == ch).count()
}

/// Start of the next run of exactly `n` backticks at or after `from`.
fn find_backtick_run(c: &[char], from: usize, n: usize) -> Option<usize> {
    let mut j = from;
    while j < c.len() {
        if c[j] == '`' {
            let m = run_length(c, j, '`');
            if m == n {
                return Some(j);
            }
            j += m;
        } else {
            j += 1;
        }
    }
    None
}

/// Start of the `n` stars that close a span opened just before `from`: after a
/// non-space, not inside a code span or an escape, and (for one star) not part of a
/// double star.
fn find_closing_stars(c: &[char], from: usize, n: usize) -> Option<usize> {
    let mut j = from;
    while j < c.len() {
        match c[j] {
            '\\' => j += 2,
            '`' => {
                let m = run_length(c, j, '`');
                j = find_backtick_run(c, j + m, m).map_or(j + m, |end| end + m);
            }
            '*' => {
                let m = run_length(c, j, '*');
                let after_text = j > from && !c[j - 1].is_whitespace();
                if after_text && (m == n || (n == 2 && m == 3)) {
                    return Some(j + m - n);
                }
                if n == 1 && m == 2 {
                    // A strong span inside an emphasis: skip to its end.
                    j = find_closing_stars(c, j + 2, 2).map_or(j + 2, |end| end + 2);
                } else {
                    j += m;
                }
            }
            _ => j += 1,
        }
    }
    None
}

/// `[text](url)` at `start`: (index of `]`, index of `)`), the url without spaces.
fn link_at(c: &[char], start: usize) -> Option<(usize, usize)> {
    let mut depth = 0usize;
    let mut j = start;
    let text_end = loop {
        match c.get(j)? {
            '\\' => j += 1,
            '[' => depth += 1,
            ']' => {
                depth -= 1;
                if depth == 0 {
                    break j;
                }
            }
            _ => {}
        }
        j += 1;
    };
    if c.get(text_end + 1) != Some(&'(') {
        return None;
    }
    let url_end = text_end + 2 + c[text_end + 2..].iter().position(|x| *x == ')')?;
    let url = &c[text_end + 2..url_end];
    (!url.is_empty() && !url.iter().any(|x| x.is_whitespace())).then_some((text_end, url_end))
}

fn push_html(out: &mut String, c: char) {
    match c {
        '&' => out.push_str("&amp;"),
        '<' => out.push_str("&lt;"),
        '>' => out.push_str("&gt;"),
        '"' => out.push_str("&quot;"),
        '\'' => out.push_str("&#39;"),
        _ => out.push(c),
    }
}

/// A table in its scrolling box: a column whose cells all read as numbers is
/// right-aligned (header too); numbers, dates and single words never wrap.
fn table_html(s: &mut String, header: &[String], rows: &[Vec<String>]) {
    let plain_rows: Vec<Vec<String>> = rows
        .iter()
        .map(|r| r.iter().map(|c| plain(c)).collect())
        .collect();
    let numeric_column: Vec<bool> = (0..header.len())
        .map(|j| {
            let mut cells = plain_rows
                .iter()
                .filter_map(|r| r.get(j))
                .filter(|c| !c.trim().is_empty())
                .peekable();
            cells.peek().is_some() && cells.all(|c| is_numeric_cell(c))
        })
        .collect();
    let class = |numeric: bool, text: &str| -> &'static str {
        match (numeric, keeps_on_one_line(text)) {
            (true, _) => " class=\"num\"",
            (false, true) => " class=\"nowrap\"",
            (false, false) => "",
        }
    };
    let _ = write!(s, "<div class=\"table-box\">\n<table>\n<thead><tr>");
    for (j, h) in header.iter().enumerate() {
        let _ = write!(
            s,
            "<th{}>{}</th>",
            if numeric_column[j] {
                " class=\"num\""
            } else {
                ""
            },
            inline_html(h)
        );
    }
    let _ = writeln!(s, "</tr></thead>\n<tbody>");
    for (row, plain_row) in rows.iter().zip(&plain_rows) {
        let _ = write!(s, "<tr>");
        for (j, (c, p)) in row.iter().zip(plain_row).enumerate() {
            let numeric = numeric_column[j] || is_numeric_cell(p);
            let _ = write!(s, "<td{}>{}</td>", class(numeric, p), inline_html(c));
        }
        let _ = writeln!(s, "</tr>");
    }
    let _ = writeln!(s, "</tbody>\n</table>\n</div>");
}

/// Whether a table cell reads as a number, possibly with the paper's value in
/// brackets, a range (`2005 -> 1999`), a product (`350.0 x 551.8`), a percentage or
/// the `--` of a missing value.
fn is_numeric_cell(cell: &str) -> bool {
    let mut any_number = false;
    for token in cell.split_whitespace() {
        let t = token.trim_matches(|c| matches!(c, '[' | ']' | '(' | ')' | ','));
        let t = t.strip_suffix('%').unwrap_or(t);
        if matches!(t, "->" | "x" | "--" | "±" | "+/-" | "") {
            continue;
        }
        let unsigned = t.trim_start_matches(['+', '-', '\u{2212}']);
        if !unsigned.starts_with(|c: char| c.is_ascii_digit()) || unsigned.parse::<f64>().is_err() {
            return false;
        }
        any_number = true;
    }
    any_number || cell.trim() == "--"
}

/// Whether a cell stays on one line: an epoch, or one word (a name, a hash, a status).
fn keeps_on_one_line(text: &str) -> bool {
    contains_iso_date(text) || !text.trim().contains(char::is_whitespace)
}

/// Whether `text` holds an ISO 8601 date (`2022-08-07`).
fn contains_iso_date(text: &str) -> bool {
    let b = text.as_bytes();
    b.windows(10).any(|w| {
        w[..4].iter().all(u8::is_ascii_digit)
            && w[4] == b'-'
            && w[5..7].iter().all(u8::is_ascii_digit)
            && w[7] == b'-'
            && w[8..].iter().all(u8::is_ascii_digit)
    })
}

fn longest_run(text: &str, c: char) -> usize {
    let (mut longest, mut run) = (0, 0);
    for ch in text.chars() {
        run = if ch == c { run + 1 } else { 0 };
        longest = longest.max(run);
    }
    longest
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sha256_matches_the_fips_180_2_examples() {
        // FIPS 180-2 Appendix B.1 ("abc") and B.2 (448-bit message); the empty
        // string digest is the standard's padding of a zero-length message.
        assert_eq!(
            sha256_hex(b"abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
        assert_eq!(
            sha256_hex(b""),
            "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855"
        );
        assert_eq!(
            sha256_hex(b"abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1"
        );
    }

    #[test]
    fn sha256_of_a_million_a_fed_in_odd_pieces() {
        // FIPS 180-2 Appendix B.3: one million repetitions of "a", fed in pieces of
        // 997 bytes so block boundaries fall everywhere.
        let data = vec![b'a'; 1_000_000];
        let mut h = Sha256::default();
        for chunk in data.chunks(997) {
            h.update(chunk);
        }
        assert_eq!(
            hex(&h.finalize()),
            "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0"
        );
    }

    #[test]
    fn data_file_description_streams_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("sw.txt");
        std::fs::write(&path, "DATATYPE CSSISpaceWeather\nrow\n").unwrap();
        let d = describe_data_file(&path).unwrap();
        // 25 + 1 + 3 + 1 bytes.
        assert_eq!(d.size_bytes, 30);
        assert_eq!(d.first_line, "DATATYPE CSSISpaceWeather");
        assert_eq!(d.sha256, sha256_hex(b"DATATYPE CSSISpaceWeather\nrow\n"));
        assert!(describe_data_file(&dir.path().join("missing")).is_err());
    }

    fn sample() -> Report {
        let mut r = Report::new("Campaign <A & B>");
        r.heading(2, "Summary")
            .paragraph("Fuel used 24.025569 kg; the *band* is 450-575 km.")
            .list(&["first", "second | piped"]);
        r.table(
            &["burn", "fuel (kg)"],
            &[
                vec!["1".into(), "1.149".into()],
                vec!["2".into(), "2.242".into()],
            ],
        )
        .unwrap();
        r.code("text", "a ``` b\n");
        r.image(
            "Perigee & apogee",
            "altitudes.svg",
            "<?xml version=\"1.0\"?>\n<svg xmlns=\"http://www.w3.org/2000/svg\"><rect/></svg>\n",
        );
        r.inputs_echoed("problem.toml", "name = \"x\" # <tag>\n");
        r.assumptions(&["No tides."]);
        r.data_files(&[DataFile {
            path: "data/egm96.gfc".into(),
            size_bytes: 12,
            sha256: "00".into(),
            first_line: "product_type gravity_field".into(),
        }]);
        r
    }

    #[test]
    fn markdown_has_every_block() {
        let md = sample().to_markdown();
        assert!(md.starts_with("# Campaign \\<A & B\\>\n"));
        assert!(md.contains("\n## Summary\n"));
        // Block text is inline Markdown and is carried as it is.
        assert!(md.contains("the *band* is"));
        assert!(md.contains("- second | piped\n"));
        assert!(md.contains("| burn | fuel (kg) |\n|---|---|\n| 1 | 1.149 |\n| 2 | 2.242 |\n"));
        // The code contains three backticks, so the fence has four.
        assert!(md.contains("````text\na ``` b\n````"));
        assert!(md.contains("![Perigee & apogee](altitudes.svg)"));
        assert!(md.contains("## Inputs echoed"));
        assert!(md.contains("```toml\nname = \"x\" # <tag>\n```"));
        assert!(md.contains("## Assumptions\n\n- No tides.\n"));
        assert!(md.contains("| `data/egm96.gfc` | 12 | 00 | `product_type gravity_field` |"));
    }

    #[test]
    fn html_is_self_contained_and_escaped() {
        let html = sample().to_html();
        assert!(html.starts_with("<!DOCTYPE html>"));
        assert!(html.contains("<title>Campaign &lt;A &amp; B&gt;</title>"));
        assert!(html.contains("<style>"));
        // The SVG is inline, without its XML declaration; nothing is linked.
        assert!(
            html.contains("<figure>\n<svg xmlns=\"http://www.w3.org/2000/svg\"><rect/></svg>\n")
        );
        assert!(!html.contains("<?xml"));
        assert!(!html.contains(" src=") && !html.contains("<link"));
        assert!(html.contains("<td class=\"num\">1.149</td>"));
        assert!(html.contains("the <em>band</em> is"));
        assert!(html.contains("<div class=\"table-box\">\n<table>"));
        assert!(html.contains("name = &quot;x&quot; # &lt;tag&gt;"));
        // Every element opened is closed.
        for tag in [
            "html", "head", "body", "table", "ul", "pre", "figure", "p", "h2", "div", "section",
            "dl", "code", "em", "strong",
        ] {
            assert_eq!(
                html.matches(&format!("<{tag}>")).count()
                    + html.matches(&format!("<{tag} ")).count(),
                html.matches(&format!("</{tag}>")).count(),
                "{tag}"
            );
        }
    }

    #[test]
    fn html_with_a_real_plot_stays_balanced() {
        let svg =
            crate::report::plot::convergence_svg("SCP", &[3.0, 2.0, 1.5], &[1e-1, 1e-4, 1e-9])
                .unwrap();
        let mut r = Report::new("Optimizer");
        r.image("Convergence", "convergence.svg", &svg);
        let html = r.to_html();
        assert!(html.contains("<figure>\n<svg"));
        assert_eq!(html.matches("<svg").count(), html.matches("</svg>").count());
        assert!(html.trim_end().ends_with("</html>"));
    }

    #[test]
    fn inline_markdown_becomes_html_and_unpaired_marks_stay_text() {
        // CommonMark's examples for the subset (spec 0.31, sections 6.1-6.3, 6.5).
        assert_eq!(
            inline_html("Status: **converged** in `apsis.toml`"),
            "Status: <strong>converged</strong> in <code>apsis.toml</code>"
        );
        assert_eq!(inline_html("a *b* c"), "a <em>b</em> c");
        assert_eq!(inline_html("``a ` b``"), "<code>a ` b</code>");
        assert_eq!(inline_html("` a `"), "<code>a</code>");
        assert_eq!(
            inline_html("\\*not\\* \\_x\\_ \\[1\\] 2005 -\\> 1999"),
            "*not* _x_ [1] 2005 -&gt; 1999"
        );
        assert_eq!(inline_html("2 * 3 * 4"), "2 * 3 * 4");
        assert_eq!(
            inline_html("**MET** and *a **b** c*"),
            "<strong>MET</strong> and <em>a <strong>b</strong> c</em>"
        );
        assert_eq!(
            inline_html("see [docs](docs/problem-file.md#montecarlo)"),
            "see <a href=\"docs/problem-file.md#montecarlo\">docs</a>"
        );
        assert_eq!(inline_html("[1] and `x"), "[1] and `x");
        assert_eq!(inline_html("<b> & \"q\""), "&lt;b&gt; &amp; &quot;q&quot;");
        // Raw text escaped for Markdown reads back as itself.
        for raw in [
            "EGM96_70.gfc",
            "a*b*c",
            "x | y",
            "[350.0, 250.0]",
            "`tick`",
            "\\",
        ] {
            assert_eq!(inline_html(&escape_inline(raw)), html_escape(raw), "{raw}");
        }
    }

    #[test]
    fn numeric_cells_and_dates() {
        for n in [
            "1.149",
            "-0.5",
            "+0.0055",
            "508.08 [508.1]",
            "2005 -> 1999",
            "350.0 x 551.8",
            "7.4 %",
            "1.2e-3",
            "--",
        ] {
            assert!(is_numeric_cell(n), "{n}");
        }
        for t in [
            "PR",
            "converged",
            "2022-08-07T05:20:37.897",
            "burn 1",
            "3 orbits",
            "x",
        ] {
            assert!(!is_numeric_cell(t), "{t}");
        }
        assert!(contains_iso_date("from 2022-08-07T05:20:37.897 on"));
        assert!(!contains_iso_date("2022-8-7"));
        let mut r = Report::new("t");
        r.table(
            &["burn", "start (UTC)", "fuel (kg)", "note"],
            &[vec![
                "1".into(),
                "2022-08-07T05:20:37.897".into(),
                "1.1 [1.2]".into(),
                "a long note".into(),
            ]],
        )
        .unwrap();
        let html = r.to_html();
        assert!(html.contains("<th class=\"num\">burn</th><th>start (UTC)</th><th class=\"num\">fuel (kg)</th><th>note</th>"), "{html}");
        assert!(html.contains("<td class=\"nowrap\">2022-08-07T05:20:37.897</td><td class=\"num\">1.1 [1.2]</td><td>a long note</td>"), "{html}");
    }

    #[test]
    fn the_summary_box_comes_first() {
        let mut r = sample();
        r.summary(&[
            ("Status", "**converged**".to_string()),
            ("Margin", "11.84 kg: MET".into()),
        ]);
        r.summary(&[("Status", "**met**".to_string())]);
        assert!(matches!(&r.blocks[0], Block::Summary(items) if items.len() == 1));
        assert_eq!(
            r.blocks
                .iter()
                .filter(|b| matches!(b, Block::Summary(_)))
                .count(),
            1
        );
        let html = r.to_html();
        let summary = html.find("<section class=\"summary\"").unwrap();
        assert!(summary < html.find("<h2>").unwrap());
        assert!(html.contains("<dt>Status</dt><dd><strong>met</strong></dd>"));
        assert!(r.to_markdown().contains("\n- **Status:** **met**\n"));
    }

    #[test]
    fn ragged_tables_are_refused() {
        let mut r = Report::new("t");
        assert!(r.table(&["a", "b"], &[vec!["1".into()]]).is_err());
        assert!(r.table::<&str>(&[], &[]).is_err());
    }

    #[test]
    fn report_files_are_written() {
        let dir = tempfile::tempdir().unwrap();
        sample().write(dir.path(), "report").unwrap();
        for name in ["report.md", "report.html", "altitudes.svg"] {
            assert!(dir.path().join(name).is_file(), "{name}");
        }
        let mut bad = Report::new("t");
        bad.image("x", "../escape.svg", "<svg/>");
        assert!(bad.write(dir.path(), "r").is_err());
    }
}
