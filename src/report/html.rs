//! `index.html`: every table and figure of a report on one self-contained page that
//! a browser opens from disk (relative links, inline CSS, no scripts). Tables come
//! from the same Markdown the `.md` files hold, converted here, so that the two
//! never disagree.

/// HTML-escapes text for element content and attribute values.
pub fn escape(s: &str) -> String {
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

/// `**bold**` and a whole-cell `*emphasis*` of a table cell, as HTML.
fn inline(cell: &str) -> String {
    let text = escape(cell);
    if let Some(inner) = text
        .strip_prefix('*')
        .and_then(|t| t.strip_suffix('*'))
        .filter(|t| !t.starts_with('*') && !t.is_empty())
    {
        return format!("<em>{inner}</em>");
    }
    let parts: Vec<&str> = text.split("**").collect();
    if parts.len().is_multiple_of(2) {
        // Unpaired "**": literal text.
        return text;
    }
    parts
        .iter()
        .enumerate()
        .map(|(i, p)| {
            if i % 2 == 1 {
                format!("<strong>{p}</strong>")
            } else {
                p.to_string()
            }
        })
        .collect()
}

/// The cells of a pipe-table line: split on unescaped `|`, trimmed, `\|` unescaped.
fn split_row(line: &str) -> Vec<String> {
    let inner = line.trim();
    let inner = inner.strip_prefix('|').unwrap_or(inner);
    let inner = inner.strip_suffix('|').unwrap_or(inner);
    let (mut cells, mut cur) = (Vec::new(), String::new());
    let mut chars = inner.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '\\' if chars.peek() == Some(&'|') => {
                chars.next();
                cur.push('|');
            }
            '|' => cells.push(std::mem::take(&mut cur)),
            _ => cur.push(c),
        }
    }
    cells.push(cur);
    cells.into_iter().map(|c| c.trim().to_string()).collect()
}

/// A Markdown pipe table (header, alignment row, body) as an HTML table. A row with
/// only its first cell filled is a group title spanning the table.
pub fn table(markdown: &str) -> String {
    let lines: Vec<&str> = markdown
        .lines()
        .filter(|l| l.trim().starts_with('|'))
        .collect();
    let Some((header, rest)) = lines.split_first() else {
        return String::new();
    };
    let head = split_row(header);
    let (align, body) = match rest.split_first() {
        Some((a, b)) => (split_row(a), b),
        None => (Vec::new(), rest),
    };
    let right: Vec<bool> = (0..head.len())
        .map(|c| align.get(c).is_some_and(|a| a.ends_with(':')))
        .collect();
    let class = |c: usize| {
        if right.get(c).copied().unwrap_or(false) {
            " class=\"r\""
        } else {
            ""
        }
    };
    let mut out = String::from("<table>\n<thead><tr>");
    for (c, h) in head.iter().enumerate() {
        out.push_str(&format!("<th{}>{}</th>", class(c), inline(h)));
    }
    out.push_str("</tr></thead>\n<tbody>\n");
    for line in body {
        let cells = split_row(line);
        if cells.len() > 1 && cells[1..].iter().all(String::is_empty) && !cells[0].is_empty() {
            out.push_str(&format!(
                "<tr class=\"group\"><td colspan=\"{}\">{}</td></tr>\n",
                head.len(),
                inline(&cells[0])
            ));
            continue;
        }
        out.push_str("<tr>");
        for (c, cell) in cells.iter().enumerate() {
            out.push_str(&format!("<td{}>{}</td>", class(c), inline(cell)));
        }
        out.push_str("</tr>\n");
    }
    out.push_str("</tbody>\n</table>\n");
    out
}

const STYLE: &str =
    "body{font-family:sans-serif;margin:2em auto;max-width:1400px;padding:0 1em;color:#222}\
table{border-collapse:collapse;margin:1em 0;font-size:14px}\
th,td{border:1px solid #ccc;padding:4px 8px;white-space:nowrap}\
th{background:#f2f2f2}.r{text-align:right}tr.group td{background:#fafafa;font-weight:bold}\
figure{margin:1.5em 0}figure img{max-width:100%;height:auto;border:1px solid #eee}\
figcaption{font-size:14px;color:#555}nav a{margin-right:1em}";

/// The page, built in reading order.
pub struct Page {
    title: String,
    body: String,
}

impl Page {
    /// An empty page titled `title`.
    pub fn new(title: &str) -> Page {
        Page {
            title: title.to_string(),
            body: String::new(),
        }
    }

    /// A heading (level 2 to 4; level 1 is the page title).
    pub fn heading(&mut self, level: u8, text: &str) {
        let l = level.clamp(2, 6);
        self.body
            .push_str(&format!("<h{l}>{}</h{l}>\n", escape(text)));
    }

    /// Plain text; `code` spans (paired backticks) become `<code>`.
    pub fn paragraph(&mut self, text: &str) {
        let parts: Vec<String> = escape(text).split('`').map(String::from).collect();
        let body = if !parts.len().is_multiple_of(2) {
            parts
                .iter()
                .enumerate()
                .map(|(i, p)| {
                    if i % 2 == 1 {
                        format!("<code>{p}</code>")
                    } else {
                        p.clone()
                    }
                })
                .collect()
        } else {
            escape(text)
        };
        self.body.push_str(&format!("<p>{body}</p>\n"));
    }

    /// "label: a · b · c" with each (text, href) a link.
    pub fn links(&mut self, label: &str, links: &[(&str, &str)]) {
        let items: Vec<String> = links
            .iter()
            .map(|(t, h)| format!("<a href=\"{}\">{}</a>", escape(h), escape(t)))
            .collect();
        self.body.push_str(&format!(
            "<p>{}: {}</p>\n",
            escape(label),
            items.join(" · ")
        ));
    }

    /// A Markdown pipe table, as HTML.
    pub fn table(&mut self, markdown: &str) {
        self.body.push_str(&table(markdown));
    }

    /// The SVG shown (it scales), linking the PNG.
    pub fn figure(&mut self, caption: &str, svg: &str, png: &str) {
        let (c, s, p) = (escape(caption), escape(svg), escape(png));
        self.body.push_str(&format!(
            "<figure><a href=\"{p}\"><img src=\"{s}\" alt=\"{c}\" loading=\"lazy\"></a>\
             <figcaption>{c} · <a href=\"{s}\">SVG</a> · <a href=\"{p}\">PNG</a></figcaption></figure>\n"
        ));
    }

    /// The whole HTML document, with the title as its heading.
    pub fn finish(self) -> String {
        let t = escape(&self.title);
        format!(
            "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
             <title>{t}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n<h1>{t}</h1>\n{}</body>\n</html>\n",
            self.body
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn markdown_tables_become_html() {
        let md =
            "| Method | A \\| B |\n| ------ | ----: |\n| *Group* |  |\n| x&y | **1 ± 2** / 3 |\n";
        let html = table(md);
        assert!(
            html.contains("<th>Method</th><th class=\"r\">A | B</th>"),
            "{html}"
        );
        assert!(html.contains("<tr class=\"group\"><td colspan=\"2\"><em>Group</em></td></tr>"));
        assert!(html.contains("<td>x&amp;y</td><td class=\"r\"><strong>1 ± 2</strong> / 3</td>"));
        assert_eq!(table("no table here"), "");
    }

    #[test]
    fn inline_markup() {
        assert_eq!(
            inline("**a** / **b**"),
            "<strong>a</strong> / <strong>b</strong>"
        );
        assert_eq!(inline("a ** b"), "a ** b");
        assert_eq!(inline("<x>"), "&lt;x&gt;");
        assert_eq!(inline("–"), "–");
    }

    #[test]
    fn page_escapes_and_links() {
        let mut p = Page::new("Report: a<b");
        p.heading(2, "Table 2");
        p.links("Files", &[("CSV", "t.csv")]);
        p.paragraph("the `all` rows & more");
        p.figure("env \"x\"", "f/x.svg", "f/x.png");
        let html = p.finish();
        assert!(html.starts_with("<!DOCTYPE html>"));
        assert!(html.contains("<title>Report: a&lt;b</title>"));
        assert!(html.contains("<h2>Table 2</h2>"));
        assert!(html.contains("<a href=\"t.csv\">CSV</a>"));
        assert!(html.contains("<p>the <code>all</code> rows &amp; more</p>"));
        assert!(html.contains("<img src=\"f/x.svg\" alt=\"env &quot;x&quot;\""));
        assert!(html.contains("<a href=\"f/x.png\">PNG</a>"));
    }
}
