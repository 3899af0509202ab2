//! Self-collision pairs: every two links with collision geometry, less adjacent links and
//! the pairs an SRDF disables.

use crate::robot::RobotModel;
use std::collections::HashSet;

/// Why an SRDF could not be read.
#[derive(Debug, thiserror::Error)]
pub enum SrdfError {
    /// Not well-formed XML.
    #[error("{file}: invalid XML: {message}")]
    Xml {
        /// The SRDF file.
        file: String,
        /// What is wrong.
        message: String,
    },
    /// A `<disable_collisions>` without both links.
    #[error("{file}: <disable_collisions> needs link1 and link2 attributes")]
    MissingLink {
        /// The SRDF file.
        file: String,
    },
    /// A `<disable_collisions>` names a link the robot lacks.
    #[error("{file}: <disable_collisions> names link '{link}', which the URDF lacks")]
    UnknownLink {
        /// The SRDF file.
        file: String,
        /// The link named.
        link: String,
    },
}

/// The link pairs (index pairs into [`RobotModel::links`], first < second) a self-collision
/// check uses: both links have collision geometry, they are not joined by a joint (adjacent),
/// and the SRDF text `srdf` (named `srdf_name` in errors), when given, does not list them in
/// a `<disable_collisions link1=".." link2=".."/>`.
pub fn self_collision_pairs(
    model: &RobotModel,
    srdf: Option<(&str, &str)>,
) -> Result<Vec<(usize, usize)>, SrdfError> {
    let key = |a: usize, b: usize| (a.min(b), a.max(b));
    let mut excluded: HashSet<(usize, usize)> = model
        .joints()
        .iter()
        .map(|j| key(j.parent, j.child))
        .collect();
    if let Some((text, name)) = srdf {
        let doc = roxmltree::Document::parse(text).map_err(|e| SrdfError::Xml {
            file: name.to_string(),
            message: e.to_string(),
        })?;
        for d in doc
            .descendants()
            .filter(|n| n.has_tag_name("disable_collisions"))
        {
            let (Some(l1), Some(l2)) = (d.attribute("link1"), d.attribute("link2")) else {
                return Err(SrdfError::MissingLink {
                    file: name.to_string(),
                });
            };
            let index = |l: &str| {
                model.link_index(l).ok_or_else(|| SrdfError::UnknownLink {
                    file: name.to_string(),
                    link: l.to_string(),
                })
            };
            excluded.insert(key(index(l1)?, index(l2)?));
        }
    }
    let with_geometry: Vec<usize> = (0..model.links().len())
        .filter(|&k| !model.links()[k].collisions.is_empty())
        .collect();
    let mut pairs = Vec::new();
    for (i, &a) in with_geometry.iter().enumerate() {
        for &b in &with_geometry[i + 1..] {
            if !excluded.contains(&key(a, b)) {
                pairs.push((a, b));
            }
        }
    }
    Ok(pairs)
}
