//! Edit distance and the one "did you mean" policy, shared by the task checker and parser,
//! the URDF loader, the input-file reader and the command line. Names are short, so the plain
//! O(mn) Levenshtein recurrence is enough; a crate would add a dependency for a dozen lines.

/// Levenshtein distance between two strings, counted in characters.
pub(crate) fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    let mut cur = vec![0; b.len() + 1];
    for (i, ca) in a.chars().enumerate() {
        cur[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let sub = prev[j] + usize::from(ca != *cb);
            cur[j + 1] = sub.min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        std::mem::swap(&mut prev, &mut cur);
    }
    prev[b.len()]
}

/// The one "did you mean" policy of the crate: the candidate `name` most plausibly is a typo of,
/// if any. In order of preference:
///
/// 1. the same name in another case (`rot_Z` → `rot_z`);
/// 2. a name that starts with `name`, at least 3 characters of it (`elbow` → `elbow_joint`);
/// 3. a name that contains `name`, at least 3 characters of it (`pan` → `shoulder_pan_joint`);
/// 4. the name closest in edit distance, ignoring case, if within max(2, len/3 + 1) edits.
///
/// Within a rank the smaller edit distance wins, then the name that sorts first, so the
/// answer does not depend on the order of `candidates`. `name` itself is never suggested.
pub fn did_you_mean<'a>(
    name: &str,
    candidates: impl IntoIterator<Item = &'a str>,
) -> Option<&'a str> {
    let lower = name.to_lowercase();
    let len = lower.chars().count();
    let limit = (len / 3 + 1).max(2);
    let mut best: Option<(u8, usize, &str)> = None;
    for c in candidates {
        if c == name {
            continue;
        }
        let cl = c.to_lowercase();
        let d = edit_distance(&lower, &cl);
        let rank = if cl == lower {
            0
        } else if len >= 3 && cl.starts_with(&lower) {
            1
        } else if len >= 3 && cl.contains(&lower) {
            2
        } else if d <= limit {
            3
        } else {
            continue;
        };
        if best.is_none_or(|b| (rank, d, c) < b) {
            best = Some((rank, d, c));
        }
    }
    best.map(|(_, _, c)| c)
}

#[cfg(test)]
mod tests {
    use super::{did_you_mean, edit_distance};

    const BUILTINS: [&str; 6] = ["rot_x", "rot_y", "rot_z", "rotvec", "sin", "cos"];
    const JOINTS: [&str; 4] = [
        "shoulder_pan_joint",
        "shoulder_lift_joint",
        "elbow_joint",
        "wrist_1_joint",
    ];

    #[test]
    fn case_insensitive_match_comes_first() {
        // rot_x and rot_z are both one edit from rot_Z; only one is the same name.
        assert_eq!(did_you_mean("rot_Z", BUILTINS), Some("rot_z"));
        assert_eq!(did_you_mean("Wrist_1_Joint", JOINTS), Some("wrist_1_joint"));
    }

    #[test]
    fn completion_then_containment_then_distance() {
        assert_eq!(did_you_mean("elbow", JOINTS), Some("elbow_joint"));
        assert_eq!(did_you_mean("lift", JOINTS), Some("shoulder_lift_joint"));
        assert_eq!(did_you_mean("elbow_jiont", JOINTS), Some("elbow_joint"));
        assert_eq!(did_you_mean("sine", BUILTINS), Some("sin"));
    }

    #[test]
    fn far_names_and_the_name_itself_are_not_suggested() {
        assert_eq!(did_you_mean("gripper", JOINTS), None);
        assert_eq!(did_you_mean("zzzzzz", BUILTINS), None);
        assert_eq!(did_you_mean("sin", ["sin"]), None);
        // Two characters are too few to complete: `co` is not taken for `cos`...
        assert_eq!(did_you_mean("xy", ["xyz_long_name"]), None);
        // ...but still within edit distance.
        assert_eq!(did_you_mean("co", BUILTINS), Some("cos"));
    }

    #[test]
    fn candidate_order_does_not_matter() {
        let mut rev = JOINTS;
        rev.reverse();
        for name in ["shoulder", "joint", "wrist_joint", "elbw_joint"] {
            assert_eq!(
                did_you_mean(name, JOINTS),
                did_you_mean(name, rev),
                "{name}"
            );
        }
    }

    #[test]
    fn edit_distance_known_values() {
        assert_eq!(edit_distance("kitten", "sitting"), 3);
        assert_eq!(edit_distance("", "abc"), 3);
        assert_eq!(edit_distance("abc", ""), 3);
        assert_eq!(edit_distance("tool_0", "tool0"), 1);
        assert_eq!(edit_distance("flaw", "lawn"), 2);
        assert_eq!(edit_distance("ü", "u"), 1);
    }
}
