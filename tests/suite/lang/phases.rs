//! Phases in the language: the phase machine's checks (snapshots of the rendered
//! diagnostics) and what a valid phased task elaborates to.

use std::path::Path;
use tasl::lang::{load_source, Code};
use tasl::task::PhaseTarget;

/// The rendered diagnostics of `src`; panics if it loads.
fn diag(src: &str) -> String {
    super::fixture_diagnostics(src, &[])
}

macro_rules! case {
    ($name:ident, $src:expr) => {
        #[test]
        fn $name() {
            insta::assert_snapshot!(stringify!($name), diag($src));
        }
    };
}

case!(
    unreachable_phase,
    "feature s = 0
phase approach { constraint a: error s = 1 gain 2 }
phase press { constraint b: error s = 2 gain 2 }
phase retract { constraint c: error s = 0 gain 2 }
transition approach -> retract when s > 0.9
transition press -> retract when s > 1.9
transition retract -> stop when s < 0.1
"
);
case!(
    phase_without_exit,
    "feature s = 0
phase approach { constraint a: error s = 1 gain 2 }
phase press { constraint b: error s = 2 gain 2 }
transition approach -> press when s > 0.9
"
);
case!(
    transition_to_unknown_phase,
    "feature s = 0
phase approach { constraint a: error s = 1 gain 2 }
phase press { constraint b: error s = 2 gain 2 }
transition approach -> pres when s > 0.9
transition press -> stop when s > 1.9
"
);
case!(
    transition_from_unknown_phase,
    "feature s = 0
phase approach { constraint a: error s = 1 gain 2 }
transition aproach -> stop when s > 0.9
"
);
case!(
    constraint_name_clash_across_phases,
    "feature s = 0
phase approach { constraint move: error s = 1 gain 2 }
phase press { constraint move: error s = 2 gain 2 }
transition approach -> press when s > 0.9
transition press -> stop when s > 1.9
"
);
case!(
    constraint_name_clash_with_common,
    "feature s = 0
constraint hold: error s = 0 gain 1 weight 0.1
phase press { constraint hold: error s = 2 gain 2 }
transition press -> stop when s > 1.9
"
);
case!(
    duplicate_phase,
    "feature s = 0
phase approach { constraint a: error s = 1 gain 2 }
phase approach { constraint b: error s = 2 gain 2 }
transition approach -> stop when s > 0.9
"
);
case!(
    transition_on_unknown_event,
    "feature s = 0
monitor touched: s > 0.9 => event contact
phase approach { constraint a: error s = 1 gain 2 }
phase press { constraint b: error s = 2 gain 2 }
transition approach -> press on contac
transition press -> stop when s > 1.9
"
);
case!(
    transition_on_event_of_another_phase,
    "feature s = 0
phase approach {
    constraint a: error s = 1 gain 2
}
phase press {
    constraint b: error s = 2 gain 2
    monitor deep: s > 1.9 => event deep
}
transition approach -> press on deep
transition press -> stop on deep
"
);
case!(
    phase_called_stop,
    "feature s = 0
phase stop { constraint a: error s = 1 gain 2 }
transition stop -> stop when s > 0.9
"
);
case!(
    transition_without_phases,
    "feature s = 0
constraint a: error s = 1 gain 2
transition approach -> stop when s > 0.9
"
);
case!(
    unknown_initial_phase,
    "feature s = 0
phase approach { constraint a: error s = 1 gain 2 }
initial phase retract
transition approach -> stop when s > 0.9
"
);

case!(
    bound_inside_a_phase,
    "feature s = 0
phase a {
    bound velocity s in [0, 1]
    constraint c: error s gain 1
}
transition a -> stop when s > 1
"
);
case!(
    transition_without_trigger,
    "feature s = 0
phase a { constraint c: error s gain 1 }
transition a -> stop s > 1
"
);

/// The codes of the phase-machine errors are `tasl::phase`, clashes `tasl::duplicate`.
#[test]
fn phase_errors_have_their_codes() {
    let codes = |src: &str| -> Vec<Code> {
        load_source(Path::new("c.task"), src, Path::new("."), &[])
            .expect_err("refused")
            .items
            .iter()
            .map(|d| d.code)
            .collect()
    };
    let unreachable = "feature s = 0\nphase a { constraint x: error s gain 1 }\n\
                       final phase b { constraint y: error s gain 1 }\n\
                       transition a -> stop when s > 1\n";
    assert_eq!(codes(unreachable), vec![Code::Phase]);
    let clash = "feature s = 0\nphase a { constraint x: error s gain 1 }\n\
                 phase b { constraint x: error s gain 1 }\n\
                 transition a -> b when s > 1\ntransition b -> stop when s > 2\n";
    assert_eq!(codes(clash), vec![Code::Duplicate]);
}

const VALID: &str = "feature s = 0
constraint common: error s gain 1 weight 0.01
monitor high: s > 0.5 => event half
phase approach {
    let goal = 1
    constraint a: error s = goal gain 2
    output a_err = s - goal
}
final phase press {
    let goal = 2                       # the same local name in another phase
    constraint b: error s = goal gain 2
    monitor done: s > 1.99 => exit
}
phase spare { constraint c: error s gain 1 }
initial phase approach
transition approach -> press on half
transition press -> spare when phase_time > 5
transition spare -> approach when s < 0.1
";

/// Constraints, monitors and outputs go to the phase they are written in; transitions keep
/// their order; `when` becomes a monitor of the `from` phase raising `from->to`.
#[test]
fn a_valid_task_elaborates_its_phases() {
    let t = load_source(Path::new("v.task"), VALID, Path::new("."), &[]).expect("loads");
    let task = &t.task;
    let names: Vec<&str> = task.constraints().iter().map(|c| c.name()).collect();
    assert_eq!(names, ["common", "a", "b", "c"]);
    let p = task.phases().expect("phases");
    let phase_names: Vec<&str> = p.phases.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(phase_names, ["approach", "press", "spare"]);
    assert_eq!(p.initial, 0);
    assert_eq!(p.phases[0].constraints, [1]);
    assert_eq!(p.phases[1].constraints, [2]);
    assert_eq!(p.phases[2].constraints, [3]);
    assert!(p.phases[1].is_final && !p.phases[0].is_final);
    let outputs: Vec<&str> = task.outputs().iter().map(|o| o.name.as_str()).collect();
    assert_eq!(outputs, ["a_err"]);
    assert_eq!(p.phases[0].outputs, [0]);
    // Monitors: high (common), done (press), then the two `when` transitions' monitors.
    let monitors: Vec<&str> = task.monitors().iter().map(|m| m.name.as_str()).collect();
    assert_eq!(
        monitors,
        ["high", "done", "press->spare", "spare->approach"]
    );
    assert_eq!(p.phases[1].monitors, [1, 2]);
    assert_eq!(p.phases[2].monitors, [3]);
    let tr: Vec<(usize, PhaseTarget, &str)> = p
        .transitions
        .iter()
        .map(|t| (t.from, t.to, t.event.as_str()))
        .collect();
    assert_eq!(
        tr,
        [
            (0, PhaseTarget::Phase(1), "half"),
            (1, PhaseTarget::Phase(2), "press->spare"),
            (2, PhaseTarget::Phase(0), "spare->approach"),
        ]
    );
}

/// A phase's `let` is local to it: using it after the phase is an unknown name.
#[test]
fn phase_lets_are_local() {
    let src = "feature s = 0
phase a { let goal = 1
          constraint x: error s = goal gain 1 }
transition a -> stop when s > 0.9
output g = goal
";
    let shown = diag(src);
    assert!(shown.contains("unknown name 'goal'"), "{shown}");
}

/// Without `initial phase`, the run starts in the first phase declared.
#[test]
fn the_first_phase_is_the_default_initial_one() {
    let src = "feature s = 0
phase b { constraint y: error s = 2 gain 1 }
phase a { constraint x: error s = 1 gain 1 }
transition b -> a when s > 1.5
transition a -> stop when s < 1.1
";
    let t = load_source(Path::new("v.task"), src, Path::new("."), &[]).expect("loads");
    assert_eq!(t.task.phases().unwrap().initial, 0);
}

/// `phase`, `transition` are reserved; `phase_time` is a built-in name.
#[test]
fn phase_words_are_reserved() {
    assert!(diag("let phase = 1\n").contains("expected a name"));
    assert!(diag("let transition = 1\n").contains("expected a name"));
    assert!(diag("let phase_time = 1\n").contains("built-in name"));
}
