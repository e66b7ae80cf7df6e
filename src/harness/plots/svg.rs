//! The SVG post-processing of the chart engine: plotters' SVG backend writes whole units, so a
//! chart is drawn [`SCALE`] times larger and its text rewritten back at logical size with two
//! decimals ([`unscale`]); a series' rank rides in the low digits of its stroke width
//! ([`tagged_width`]) and comes back as its dash pattern ([`DASHES`]).
/// Drawing scale: plotters' SVG backend writes whole units, so a chart is drawn `SCALE` times
/// larger and written back at its logical size with two decimals ([`unscale`]): sub-pixel
/// coordinates, so a slowly curving path keeps its curvature.
pub(super) const SCALE: u32 = 100;

/// `v` logical pixels in drawing units.
pub(super) fn sp(v: u32) -> u32 {
    v * SCALE
}

/// `v` logical pixels in drawing units (signed).
pub(super) fn si(v: i32) -> i32 {
    v * SCALE as i32
}

/// Dash patterns (SVG `stroke-dasharray`, logical px) of the series of a chart, in order.
pub const DASHES: [&str; 8] = [
    "",
    "9 4",
    "2 3",
    "12 4 2 4",
    "5 5",
    "16 4",
    "10 3 2 3 2 3",
    "1 6",
];

/// The dash pattern of the k-th series of a chart.
pub fn dash_of(k: usize) -> &'static str {
    DASHES[k % DASHES.len()]
}

/// The stroke width that tags the k-th series: [`unscale`] reads `k` back to add its dashes.
pub(super) fn tagged_width(width: u32, k: usize) -> u32 {
    sp(width) + (k as u32 % (SCALE - 1)) + 1
}

/// `v / SCALE` with at most two decimals (no `-0`).
fn logical(v: f64) -> String {
    let s = format!("{:.2}", v / SCALE as f64);
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.to_string()
    }
}

/// Attributes holding lengths in drawing units.
const LENGTHS: [&str; 13] = [
    "x",
    "y",
    "x1",
    "y1",
    "x2",
    "y2",
    "width",
    "height",
    "cx",
    "cy",
    "r",
    "font-size",
    "viewBox",
];

/// One attribute value back in logical px; a tagged stroke width (see [`tagged_width`]) sets
/// `dash` to its series' pattern.
fn attribute(name: &str, value: &str, dash: &mut Option<&'static str>) -> String {
    let num = |t: &str| {
        t.parse::<f64>()
            .map(logical)
            .unwrap_or_else(|_| t.to_string())
    };
    match name {
        "points" => value
            .split_whitespace()
            .map(|p| {
                let (a, b) = p.split_once(',').unwrap_or((p, ""));
                format!("{},{}", num(a), num(b))
            })
            .collect::<Vec<_>>()
            .join(" "),
        "stroke-width" => {
            let w: u32 = value.parse().unwrap_or(SCALE);
            let tag = w % SCALE;
            if tag != 0 {
                *dash = Some(dash_of(tag as usize - 1));
            }
            logical((w - tag) as f64)
        }
        "transform" => match value
            .strip_prefix("rotate(")
            .and_then(|v| v.strip_suffix(')'))
        {
            Some(args) => {
                let mut parts = args.split(',').map(str::trim);
                let angle = parts.next().unwrap_or("0").to_string();
                let rest: Vec<String> = parts.map(num).collect();
                format!("rotate({})", [vec![angle], rest].concat().join(", "))
            }
            None => value.to_string(),
        },
        n if LENGTHS.contains(&n) => value.split(' ').map(num).collect::<Vec<_>>().join(" "),
        _ => value.to_string(),
    }
}

/// One tag `<… a="v" …>` back in logical px, with the dash pattern of a tagged series.
fn unscale_tag(t: &str) -> String {
    let mut out = String::with_capacity(t.len());
    let mut dash = None;
    let mut rest = t;
    while let Some(k) = rest.find("=\"") {
        let name_start = rest[..k].rfind(' ').map_or(0, |s| s + 1);
        let vs = k + 2;
        let ve = rest[vs..].find('"').map_or(rest.len(), |e| vs + e);
        out.push_str(&rest[..vs]);
        out.push_str(&attribute(&rest[name_start..k], &rest[vs..ve], &mut dash));
        rest = &rest[ve..];
    }
    out.push_str(rest);
    match dash {
        Some(d) if !d.is_empty() => out.replacen(
            " stroke-width=",
            &format!(" stroke-dasharray=\"{d}\" stroke-width="),
            1,
        ),
        _ => out,
    }
}

/// The SVG drawn at [`SCALE`] back at logical size: every length divided by `SCALE` and
/// written with two decimals, tagged series given their dash patterns.
pub(super) fn unscale(svg: &str) -> String {
    let mut out = String::with_capacity(svg.len());
    let mut rest = svg;
    while let Some(i) = rest.find('<') {
        out.push_str(&rest[..i]);
        let j = rest[i..].find('>').map_or(rest.len(), |j| i + j + 1);
        out.push_str(&unscale_tag(&rest[i..j]));
        rest = &rest[j..];
    }
    out.push_str(rest);
    out
}
