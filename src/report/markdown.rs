//! A padded Markdown pipe table, shared by the MuJoCo tables.

/// `rows[0]` is the header. Columns from `right_from` on are right-aligned; every
/// column is padded to its widest cell so that the raw file reads as a table too.
pub fn pipe_table(rows: &[Vec<String>], right_from: usize) -> String {
    let cols = rows.iter().map(Vec::len).max().unwrap_or(0);
    let cell = |r: &Vec<String>, c: usize| r.get(c).map_or("", String::as_str).to_string();
    let widths: Vec<usize> = (0..cols)
        .map(|c| {
            rows.iter()
                .map(|r| cell(r, c).chars().count())
                .max()
                .unwrap_or(0)
                .max(3)
        })
        .collect();
    let pad = |s: &str, c: usize| {
        let fill = " ".repeat(widths[c] - s.chars().count());
        if c >= right_from {
            format!("{fill}{s}")
        } else {
            format!("{s}{fill}")
        }
    };
    let mut out = String::new();
    for (i, r) in rows.iter().enumerate() {
        let padded: Vec<String> = (0..cols).map(|c| pad(&cell(r, c), c)).collect();
        out.push_str(&format!("| {} |\n", padded.join(" | ")));
        if i == 0 {
            let sep: Vec<String> = widths
                .iter()
                .enumerate()
                .map(|(c, &w)| {
                    if c >= right_from {
                        format!("{}:", "-".repeat(w - 1))
                    } else {
                        "-".repeat(w)
                    }
                })
                .collect();
            out.push_str(&format!("| {} |\n", sep.join(" | ")));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pads_and_aligns() {
        let rows = vec![
            vec!["Method".to_string(), "x".to_string()],
            vec!["a".to_string(), "12.5".to_string()],
            vec!["*group*".to_string()],
        ];
        assert_eq!(
            pipe_table(&rows, 1),
            "| Method  |    x |\n| ------- | ---: |\n| a       | 12.5 |\n| *group* |      |\n"
        );
    }
}
