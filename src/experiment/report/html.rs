//! `report.html`: the Markdown report's tables, with the plots embedded as
//! SVG so that it is one self-contained file.

use super::stats::ExperimentPart;
use super::table::{curve_lines, minutes, rows, HEADER};
use std::fmt::Write;
use std::path::Path;

fn escape(text: &str) -> String {
    text.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// `report.html`: the same tables, the plots embedded as SVG read from each
/// results directory under `out`.
pub fn html(parts: &[ExperimentPart], out: &Path) -> String {
    let mut s = String::from(
        "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>ooi reproduction</title>\n<style>\
         body{font-family:sans-serif;max-width:1000px;margin:2em auto;color:#222}\
         table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #ccc;padding:4px 8px;text-align:left}\
         th{background:#f3f3f3}.no{color:#b00;font-weight:bold}svg{max-width:100%;height:auto}</style></head><body>\n\
         <h1>Reproduction of Steckelmacher et al., AAAI 2018</h1>\n",
    );
    let total: f64 = parts.iter().map(|p| p.wall_seconds).sum();
    let _ = writeln!(s, "<p>{} experiments, {} of wall time.</p>", parts.len(), minutes(total));
    for part in parts {
        let _ = writeln!(
            s,
            "<h2>{}</h2>\n<p>{} — wall time {}</p>\n<table><tr>{}</tr>",
            escape(&part.name),
            escape(&part.description),
            minutes(part.wall_seconds),
            HEADER.iter().map(|h| format!("<th>{}</th>", escape(h))).collect::<String>()
        );
        for row in rows(part) {
            let cells: String = row
                .iter()
                .map(|c| match c.strip_prefix("**").and_then(|c| c.strip_suffix("**")) {
                    Some(c) => format!("<td class=\"no\">{}</td>", escape(c)),
                    None => format!("<td>{}</td>", escape(c)),
                })
                .collect();
            let _ = writeln!(s, "<tr>{cells}</tr>");
        }
        let _ = writeln!(s, "</table>");
        for line in curve_lines(part) {
            let _ = writeln!(s, "<p>{}</p>", escape(&line));
        }
        match std::fs::read_to_string(out.join(&part.name).join("plot.svg")) {
            // The SVG is drawn by this crate: no script, no external reference.
            Ok(svg) => s.push_str(svg.find("<svg").map_or("", |i| &svg[i..])),
            Err(e) => {
                let _ = writeln!(s, "<p>(no plot: {})</p>", escape(&e.to_string()));
            }
        }
        s.push('\n');
    }
    s.push_str("</body></html>\n");
    s
}
