//! Checks on the raw URDF XML, before urdf-rs sees it.
//!
//! urdf-rs reports many defects without saying where (`invalid float literal`, `missing field
//! xyz`, `duplicate field origin`), and it silently drops tokens of a vector attribute that
//! are not numbers (`xyz="0 0.1 junk 0"` reads as `0 0.1 0`). These checks give each such
//! defect a message naming the element, the attribute and the link or joint, and they reject
//! files that still contain xacro macros (whose content urdf-rs would silently drop).
use xml::{Element, Xml};

/// Element children of `e`.
pub(crate) fn children(e: &Element) -> impl Iterator<Item = &Element> {
    e.children.iter().filter_map(|c| match c {
        Xml::ElementNode(e) => Some(e),
        _ => None,
    })
}

/// XML attribute-value normalization (XML 1.0 §3.3.3): tab, CR and LF become spaces. The
/// parser used here keeps them, and urdf-rs then fails on `rpy="0\t0 1"`.
pub(crate) fn normalize_whitespace(e: &mut Element) {
    for v in e.attributes.values_mut() {
        if v.contains(['\t', '\n', '\r']) {
            *v = v.replace(['\t', '\n', '\r'], " ");
        }
    }
    for c in e.children.iter_mut() {
        if let Xml::ElementNode(child) = c {
            normalize_whitespace(child);
        }
    }
}

fn is_xacro(e: &Element) -> bool {
    e.ns.as_deref().is_some_and(|ns| ns.contains("xacro"))
}

/// The first element in a xacro namespace (`<xacro:include>`, `<xacro:arm>`...), as a path.
pub(crate) fn find_xacro_element(e: &Element, path: &str) -> Option<String> {
    for c in children(e) {
        let here = format!("{path} > <{}>", c.name);
        if is_xacro(c) {
            return Some(format!("<xacro:{}> (in {path})", c.name));
        }
        if let Some(found) = find_xacro_element(c, &here) {
            return Some(found);
        }
    }
    None
}

/// Checks that attribute `attr` of `e`, if present, holds exactly `n` numbers.
/// `owner` names where `e` sits, e.g. "joint 'elbow'".
pub(crate) fn numbers(e: &Element, attr: &str, n: usize, owner: &str) -> Result<(), String> {
    let Some(v) = e.get_attribute(attr, None) else {
        return Ok(());
    };
    let at = || format!("<{} {attr}=\"{v}\"> of {owner}", e.name);
    if v.contains("${") || v.contains("$(") {
        return Err(format!(
            "{} holds an unexpanded xacro expression; run `xacro` on the file first",
            at()
        ));
    }
    let tokens: Vec<&str> = v.split_whitespace().collect();
    if tokens.len() != n {
        let expected = if n == 1 {
            "one number".to_string()
        } else {
            format!("{n} numbers")
        };
        return Err(format!(
            "{}: expected {expected}, found {} value(s)",
            at(),
            tokens.len()
        ));
    }
    for t in tokens {
        if t.parse::<f64>().is_err() {
            return Err(format!("{}: '{t}' is not a number", at()));
        }
    }
    Ok(())
}

/// Fails if `e` has more than one child called `tag`.
pub(crate) fn at_most_one(e: &Element, tag: &str, owner: &str) -> Result<(), String> {
    let count = children(e).filter(|c| c.name == tag).count();
    if count > 1 {
        return Err(format!(
            "{owner} has {count} <{tag}> elements; at most one is allowed"
        ));
    }
    Ok(())
}

/// Checks an `<origin>` child of `e`, if any.
pub(crate) fn origin(e: &Element, owner: &str) -> Result<(), String> {
    at_most_one(e, "origin", owner)?;
    if let Some(o) = e.get_child("origin", None) {
        numbers(o, "xyz", 3, owner)?;
        numbers(o, "rpy", 3, owner)?;
        numbers(o, "quat_xyzw", 4, owner)?;
    }
    Ok(())
}

/// Attributes of a shape with the count of numbers each holds.
type ShapeAttrs = &'static [(&'static str, usize)];

/// Checks the `<geometry>` of a `<visual>` or `<collision>`: exactly one known shape with its
/// required attributes, all numbers.
pub(crate) fn geometry(g: &Element, owner: &str) -> Result<(), String> {
    let shapes: Vec<&Element> = children(g).collect();
    let shape = match shapes.as_slice() {
        [] => {
            return Err(format!(
                "<geometry> of {owner} is empty; expected one of <box>, <cylinder>, <sphere>, <capsule>, <mesh>"
            ))
        }
        [s] => *s,
        more => {
            return Err(format!(
                "<geometry> of {owner} has {} shapes; expected exactly one",
                more.len()
            ))
        }
    };
    let (required, optional): (ShapeAttrs, ShapeAttrs) = match shape.name.as_str() {
        "box" => (&[("size", 3)], &[]),
        "cylinder" | "capsule" => (&[("radius", 1), ("length", 1)], &[]),
        "sphere" => (&[("radius", 1)], &[]),
        "mesh" => {
            if shape.get_attribute("filename", None).is_none() {
                return Err(format!("<mesh> of {owner} has no filename attribute"));
            }
            (&[], &[("scale", 3)])
        }
        other => {
            return Err(format!(
                "<geometry> of {owner} has unknown shape <{other}>; expected one of <box>, <cylinder>, <sphere>, <capsule>, <mesh>"
            ))
        }
    };
    for &(a, n) in required {
        if shape.get_attribute(a, None).is_none() {
            return Err(format!("<{}> of {owner} has no {a} attribute", shape.name));
        }
        numbers(shape, a, n, owner)?;
    }
    for &(a, n) in optional {
        numbers(shape, a, n, owner)?;
    }
    Ok(())
}

/// Checks every `<visual>` and `<collision>` of a link.
pub(crate) fn visuals_and_collisions(link: &Element, name: &str) -> Result<(), String> {
    let total = |tag: &str| children(link).filter(|s| s.name == tag).count();
    let (n_visual, n_collision) = (total("visual"), total("collision"));
    let (mut visuals, mut collisions) = (0, 0);
    for sub in children(link) {
        let (count, of) = match sub.name.as_str() {
            "visual" => (&mut visuals, n_visual),
            "collision" => (&mut collisions, n_collision),
            _ => continue,
        };
        *count += 1;
        // Numbered only when the link has several, so the message points at the right one.
        let owner = if of > 1 {
            format!("<{}> #{count} of link '{name}'", sub.name)
        } else {
            format!("<{}> of link '{name}'", sub.name)
        };
        origin(sub, &owner)?;
        at_most_one(sub, "geometry", &owner)?;
        match sub.get_child("geometry", None) {
            None => return Err(format!("{owner} has no <geometry>")),
            Some(g) => geometry(g, &owner)?,
        }
    }
    Ok(())
}

/// Checks the numbers of an `<inertial>`.
pub(crate) fn inertial(i: &Element, link: &str) -> Result<(), String> {
    let owner = format!("the <inertial> of link '{link}'");
    origin(i, &owner)?;
    for tag in ["mass", "inertia"] {
        at_most_one(i, tag, &owner)?;
    }
    if let Some(m) = i.get_child("mass", None) {
        numbers(m, "value", 1, &owner)?;
    }
    if let Some(t) = i.get_child("inertia", None) {
        for a in ["ixx", "ixy", "ixz", "iyy", "iyz", "izz"] {
            numbers(t, a, 1, &owner)?;
        }
    }
    Ok(())
}

/// Checks the numbers and the element counts of a `<joint>`.
pub(crate) fn joint(j: &Element, name: &str) -> Result<(), String> {
    let owner = format!("joint '{name}'");
    for tag in ["parent", "child", "axis", "limit", "mimic"] {
        at_most_one(j, tag, &owner)?;
    }
    origin(j, &owner)?;
    if let Some(a) = j.get_child("axis", None) {
        numbers(a, "xyz", 3, &owner)?;
    }
    if let Some(l) = j.get_child("limit", None) {
        for a in ["lower", "upper", "effort", "velocity"] {
            numbers(l, a, 1, &owner)?;
        }
    }
    if let Some(m) = j.get_child("mimic", None) {
        for a in ["multiplier", "offset"] {
            numbers(m, a, 1, &owner)?;
        }
    }
    Ok(())
}

/// Element nesting beyond which a file is refused before any XML parser sees it: the parsers
/// (this crate's and urdf-rs's) recurse once per level, and a real URDF nests about five deep.
pub(crate) const MAX_XML_DEPTH: usize = 1000;

/// The 1-based line where the element nesting of `text` first exceeds [`MAX_XML_DEPTH`], if
/// it does. A scan of the tags only (comments, CDATA, declarations and quoted attribute
/// values skipped): it cannot recurse, and malformed XML is left to the parser to report.
pub(crate) fn too_deep(text: &str) -> Option<usize> {
    let b = text.as_bytes();
    let mut depth = 0usize;
    let mut i = 0;
    let skip_to = |from: usize, end: &[u8]| -> usize {
        b[from..]
            .windows(end.len())
            .position(|w| w == end)
            .map_or(b.len(), |p| from + p + end.len())
    };
    while i < b.len() {
        if b[i] != b'<' {
            i += 1;
            continue;
        }
        let rest = &b[i..];
        if rest.starts_with(b"<!--") {
            i = skip_to(i + 4, b"-->");
        } else if rest.starts_with(b"<![CDATA[") {
            i = skip_to(i + 9, b"]]>");
        } else if rest.starts_with(b"<?") {
            i = skip_to(i + 2, b"?>");
        } else if rest.starts_with(b"<!") {
            i = skip_to(i + 2, b">");
        } else if rest.starts_with(b"</") {
            depth = depth.saturating_sub(1);
            i = skip_to(i + 2, b">");
        } else {
            // An opening tag: find its end outside quoted attribute values.
            let mut j = i + 1;
            let mut quote = None;
            while j < b.len() {
                match (quote, b[j]) {
                    (None, b'"' | b'\'') => quote = Some(b[j]),
                    (Some(q), c) if c == q => quote = None,
                    (None, b'>') => break,
                    _ => {}
                }
                j += 1;
            }
            if j >= b.len() || b[j - 1] != b'/' {
                depth += 1;
                if depth > MAX_XML_DEPTH {
                    return Some(text[..i].matches('\n').count() + 1);
                }
            }
            i = j + 1;
        }
    }
    None
}

#[cfg(test)]
mod depth_tests {
    use super::*;

    #[test]
    fn counts_nesting_not_siblings() {
        let flat = "<robot>".to_string() + &"<link name='a'/>".repeat(5000) + "</robot>";
        assert_eq!(too_deep(&flat), None);
        let deep = "<a>\n".repeat(MAX_XML_DEPTH + 1);
        assert_eq!(too_deep(&deep), Some(MAX_XML_DEPTH + 1));
        // Comments, CDATA and quoted `>` do not count.
        let tricky = "<robot a='x>y'><!-- <b><b> --><![CDATA[<c>]]><?pi <d>?></robot>";
        assert_eq!(too_deep(tricky), None);
    }
}
