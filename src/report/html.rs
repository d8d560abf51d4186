//! The page: sections of text, tables and figures, with inline CSS (no scripts, no links
//! to anything outside the file).

/// Escapes text for HTML.
pub fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

const CSS: &str = "body{font-family:sans-serif;margin:16px 22px;color:#222;max-width:1400px}\
h1{font-size:22px;margin:4px 0}h2{font-size:17px;margin:18px 0 6px;border-bottom:1px solid #ddd}\
p.note{color:#555;font-size:13px;margin:4px 0 8px}\
p.warn{color:#7a3b00;background:#fff1d6;border-left:4px solid #e69500;font-size:13px;margin:4px 0 8px;padding:4px 8px}\
table{border-collapse:collapse;font-size:13px;margin:4px 0 8px}\
td,th{border:1px solid #ccc;padding:2px 7px;text-align:right}th{background:#f2f2f2}\
td.l,th.l{text-align:left}tr.bad td{background:#fde2e2}summary{font-size:13px;cursor:pointer;margin:4px 0}\
.row{display:flex;flex-wrap:wrap;gap:10px}\
figure.plot{margin:0;border:2px solid;padding:0;line-height:0}\
figure.plot svg{display:block}";

/// A page under construction.
pub struct Page {
    body: String,
    figures: usize,
}

impl Page {
    pub fn new() -> Page {
        Page {
            body: String::new(),
            figures: 0,
        }
    }

    pub fn h1(&mut self, t: &str) {
        self.body.push_str(&format!("<h1>{}</h1>\n", esc(t)));
    }

    /// A section heading with an anchor.
    pub fn h2(&mut self, id: &str, t: &str) {
        self.body
            .push_str(&format!("<h2 id=\"{}\">{}</h2>\n", esc(id), esc(t)));
    }

    pub fn note(&mut self, t: &str) {
        self.body.push_str(&format!("<p class=\"note\">{}</p>\n", esc(t)));
    }

    /// A warning: something the reader must not miss (a calibration that did not converge,
    /// or that does worse than frames only at held-out poses).
    pub fn warn(&mut self, t: &str) {
        self.body
            .push_str(&format!("<p class=\"note warn\">&#9888; {}</p>\n", esc(t)));
    }

    /// A table folded under a summary line (native `<details>`, no script).
    pub fn folded_table(&mut self, summary: &str, head: &[&str], rows: &[(bool, Vec<String>)], left: usize) {
        self.body
            .push_str(&format!("<details><summary>{}</summary>\n", esc(summary)));
        self.table(head, rows, left);
        self.body.push_str("</details>\n");
    }

    /// A table; the first `left` columns are left-aligned; rows flagged `true` are red.
    pub fn table(&mut self, head: &[&str], rows: &[(bool, Vec<String>)], left: usize) {
        let cls = |k: usize| if k < left { " class=\"l\"" } else { "" };
        self.body.push_str("<table><tr>");
        for (k, h) in head.iter().enumerate() {
            self.body.push_str(&format!("<th{}>{}</th>", cls(k), esc(h)));
        }
        self.body.push_str("</tr>\n");
        for (bad, r) in rows {
            self.body
                .push_str(if *bad { "<tr class=\"bad\">" } else { "<tr>" });
            for (k, c) in r.iter().enumerate() {
                self.body.push_str(&format!("<td{}>{}</td>", cls(k), esc(c)));
            }
            self.body.push_str("</tr>\n");
        }
        self.body.push_str("</table>\n");
    }

    /// A row of figures (SVG texts); each figure's border colour is `rgb(200,200,100+k)`
    /// for the k-th figure of the page (see the module docs of `report`).
    pub fn figures(&mut self, svgs: Vec<String>) {
        if svgs.is_empty() {
            return;
        }
        self.body.push_str("<div class=\"row\">\n");
        for svg in svgs {
            let k = self.figures;
            self.figures += 1;
            self.body.push_str(&format!(
                "<figure class=\"plot\" id=\"fig{k}\" style=\"border-color:rgb(200,200,{})\">{svg}</figure>\n",
                100 + k
            ));
        }
        self.body.push_str("</div>\n");
    }

    pub fn finish(self, title: &str) -> String {
        format!(
            "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\
             <meta name=\"poecal-figures\" content=\"{}\"><title>{}</title><style>{CSS}</style></head>\n<body>\n{}</body></html>\n",
            self.figures,
            esc(title),
            self.body
        )
    }
}
