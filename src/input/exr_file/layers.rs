//! Which layer of an EXR is the picture: the candidates (parts, layers and
//! views with R, G and B or Y and chroma), the one chosen by `--layer` or
//! by default, and their names in messages.

/// A readable set of channels inside one part: `prefix` + `R`,`G`,`B` or `Y`.
#[derive(Debug, Clone)]
pub(super) struct Candidate {
    pub(super) part: usize,
    pub(super) part_name: Option<String>,
    pub(super) prefix: String,
    pub(super) kind: Kind,
    /// The view of a multi-view part (`multiView`) the channels are of: the
    /// unprefixed ones are the first, default view's.
    pub(super) view: Option<String>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Kind {
    Rgb,
    LumChroma,
    Lum,
}

pub(super) fn split_channel(name: &str) -> (&str, &str) {
    match name.rfind('.') {
        Some(i) => (&name[..i], &name[i + 1..]),
        None => ("", name),
    }
}

pub(super) fn candidates(meta: &exr::meta::MetaData) -> Vec<Candidate> {
    let mut out = Vec::new();
    for (part, header) in meta.headers.iter().enumerate() {
        if header.deep {
            continue;
        }
        let views: Vec<String> =
            header.own_attributes.multi_view_names.iter().flatten().map(|t| t.to_string()).collect();
        let mut prefixes: Vec<String> =
            header.channels.list.iter().map(|c| split_channel(&c.name.to_string()).0.to_string()).collect();
        prefixes.sort();
        prefixes.dedup();
        for prefix in prefixes {
            let has = |base: &str| {
                header.channels.list.iter().any(|c| {
                    let n = c.name.to_string();
                    let (p, b) = split_channel(&n);
                    p == prefix && b == base
                })
            };
            let kind = if has("R") && has("G") && has("B") {
                Kind::Rgb
            } else if has("Y") && has("RY") && has("BY") {
                Kind::LumChroma
            } else if has("Y") {
                Kind::Lum
            } else {
                continue;
            };
            let view = match prefix.as_str() {
                "" => views.first().cloned(),
                p => views.iter().find(|v| *v == p).cloned(),
            };
            out.push(Candidate {
                part,
                part_name: header
                    .own_attributes
                    .layer_name
                    .as_ref()
                    .map(|t| t.to_string())
                    .filter(|n| !n.is_empty()),
                prefix,
                kind,
                view,
            });
        }
    }
    out
}

pub(super) fn choose(cands: &[Candidate], layer: Option<&str>) -> Option<Candidate> {
    match layer {
        None => cands.first().cloned(),
        Some(want) => cands
            .iter()
            .find(|c| {
                let full = match &c.part_name {
                    Some(p) if !c.prefix.is_empty() => format!("{p}.{}", c.prefix),
                    Some(p) => p.clone(),
                    None => c.prefix.clone(),
                };
                full == want
                    || c.prefix == want
                    || c.part_name.as_deref() == Some(want)
                    || c.view.as_deref() == Some(want)
            })
            .cloned(),
    }
}

pub(super) fn describe(c: &Candidate) -> String {
    let name = match (&c.part_name, c.prefix.as_str()) {
        (Some(p), "") => p.clone(),
        (Some(p), q) => format!("{p}.{q}"),
        (None, "") => "(default)".into(),
        (None, q) => q.into(),
    };
    match &c.view {
        Some(v) if c.prefix.is_empty() => format!("{name} (view {v})"),
        _ => name,
    }
}
