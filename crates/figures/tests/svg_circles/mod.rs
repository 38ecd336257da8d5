//! Reads the tip markers back out of a drawn SVG: the centres of its filled circles of the
//! tip marker's radius, as the file says (an independent reading of the output, not the
//! drawing code's own account).

/// `(cx, cy)` of every `<circle>` with `r` = the tip radius and a fill.
pub fn filled(svg: &str) -> Vec<(i32, i32)> {
    let r = figures::draw::TIP_RADIUS_PX.to_string();
    svg.split("<circle")
        .skip(1)
        .filter_map(|rest| {
            let tag = &rest[..rest.find('>')?];
            let attr = |name: &str| {
                let at = tag.find(&format!(" {name}=\""))? + name.len() + 3;
                let end = tag[at..].find('"')?;
                Some(tag[at..at + end].to_owned())
            };
            let fill = attr("fill")?;
            (attr("r")? == r && fill != "none")
                .then(|| Some((attr("cx")?.parse().ok()?, attr("cy")?.parse().ok()?)))
                .flatten()
        })
        .collect()
}
