//! pest parser for `.task` files and the lowering of its parse tree into the AST.

use super::ast::*;
use super::diagnostic::{Code, Diagnostic};
use pest::iterators::Pair;
use pest::Parser;
use std::collections::BTreeSet;

/// The pest parser generated from the grammar; its `Rule` enum is generated code, private to
/// the parser in all but name.
#[allow(missing_docs)]
mod generated {
    #[derive(pest_derive::Parser)]
    #[grammar = "../grammar/task.pest"]
    pub(crate) struct TaskParser;
}
use generated::{Rule, TaskParser};

/// Nesting depth beyond which an expression is refused (keeps recursion off the stack limit).
const MAX_DEPTH: usize = 200;

/// Parses a whole task file.
pub fn parse(source: &str) -> Result<TaskFile, Vec<Diagnostic>> {
    if let Some(d) = too_deep(source) {
        return Err(vec![d]);
    }
    pest::set_error_detail(true);
    // pest recurses once per nesting level (the power rule is right-recursive) and gives up,
    // with a bare syntax error, when its stack runs low: parse on a stack of our own so the
    // limits above, not the caller's thread, decide what is too deep.
    let mut pairs = stacker::grow(PARSE_STACK, || TaskParser::parse(Rule::file, source))
        .map_err(|e| vec![syntax_error(source, e)])?;
    let file = pairs.next().expect("the file rule always yields one pair");
    if let Some(d) = too_many_operators(&file) {
        return Err(vec![d]);
    }
    let mut stmts = Vec::new();
    for p in file.into_inner() {
        if p.as_rule() == Rule::EOI {
            continue;
        }
        stmts.push(stmt(p));
    }
    Ok(TaskFile { stmts })
}

/// Stack of the pest parse (bytes; reserved, and committed only as it is used).
const PARSE_STACK: usize = 64 * 1024 * 1024;

/// `^` allowed on one line: the power rule is right-recursive, and pest gives up on chains of
/// a few thousand with a bare "expected something else".
const MAX_POWERS_PER_LINE: usize = 1000;

/// Refuses absurdly nested brackets and power chains before pest or the checker recurse into
/// them.
fn too_deep(source: &str) -> Option<Diagnostic> {
    let mut line_start = 0;
    for line in source.split_inclusive('\n') {
        let code = line.split('#').next().unwrap_or("");
        if code.matches('^').count() > MAX_POWERS_PER_LINE {
            let at = line_start + code.find('^').unwrap_or(0);
            return Some(
                Diagnostic::new(
                    Code::TooDeep,
                    format!("more than {MAX_POWERS_PER_LINE} `^` on one line"),
                    Span::new(at, at + 1),
                    "the chain starts here",
                )
                .with_help("split it into `let` steps"),
            );
        }
        line_start += line.len();
    }
    let mut depth = 0usize;
    for (i, c) in source.char_indices() {
        match c {
            '(' | '[' => {
                depth += 1;
                if depth > MAX_DEPTH {
                    return Some(Diagnostic::new(
                        Code::Syntax,
                        format!("brackets nested more than {MAX_DEPTH} deep"),
                        Span::new(i, i + 1),
                        "too deep",
                    ));
                }
            }
            ')' | ']' => depth = depth.saturating_sub(1),
            _ => {}
        }
    }
    None
}

/// Operators one expression may chain or nest (`a + b + …`, `- - x`, `a ^ b ^ …`), counted
/// before the syntax tree is built: the tree, and every pass over it, is as deep as the chain.
/// Far above any written task; split longer ones with `let`.
pub(crate) const MAX_OPERATOR_DEPTH: usize = 2000;

/// The first expression of the parse chaining more than [`MAX_OPERATOR_DEPTH`] operators.
/// Walks the parse with an explicit stack, so the check itself cannot overflow.
fn too_many_operators(file: &Pair<Rule>) -> Option<Diagnostic> {
    let mut stack = vec![(file.clone(), 0usize)];
    while let Some((p, depth)) = stack.pop() {
        let children: Vec<Pair<Rule>> = p.clone().into_inner().collect();
        let ops = match p.as_rule() {
            Rule::expr | Rule::term => children
                .iter()
                .filter(|c| matches!(c.as_rule(), Rule::add_op | Rule::mul_op))
                .count(),
            Rule::unary => children.len().saturating_sub(1),
            Rule::power | Rule::postfix => children.len().saturating_sub(1),
            _ => 0,
        };
        let depth = depth + ops;
        if depth > MAX_OPERATOR_DEPTH {
            let s = span_of(&p);
            return Some(
                Diagnostic::new(
                    Code::TooDeep,
                    format!("this expression chains more than {MAX_OPERATOR_DEPTH} operators"),
                    Span::new(s.start, s.start + 1),
                    "the chain starts here",
                )
                .with_help("split it into `let` steps"),
            );
        }
        stack.extend(children.into_iter().map(|c| (c, depth)));
    }
    None
}

fn span_of(p: &Pair<Rule>) -> Span {
    let s = p.as_span();
    Span::new(s.start(), s.end())
}

fn ident(p: Pair<Rule>) -> Ident {
    Ident {
        name: p.as_str().to_string(),
        span: span_of(&p),
    }
}

/// Skips keyword tokens, which carry no information beyond the rule they start.
fn significant(p: Pair<Rule>) -> impl Iterator<Item = Pair<Rule>> {
    p.into_inner().filter(|q| !is_keyword_rule(q.as_rule()))
}

/// The keywords that start a declaration.
fn is_declaration_keyword(r: Rule) -> bool {
    matches!(
        r,
        Rule::kw_robot
            | Rule::kw_model
            | Rule::kw_param
            | Rule::kw_const
            | Rule::kw_input
            | Rule::kw_feature
            | Rule::kw_let
            | Rule::kw_constraint
            | Rule::kw_bound
            | Rule::kw_limits
            | Rule::kw_monitor
            | Rule::kw_output
            | Rule::kw_duration
            | Rule::kw_environment
            | Rule::kw_phase
            | Rule::kw_transition
            | Rule::kw_initial_phase
            | Rule::kw_final
    )
}

fn is_keyword_rule(r: Rule) -> bool {
    is_declaration_keyword(r)
        || matches!(
            r,
            Rule::kw_urdf
                | Rule::kw_load
                | Rule::kw_error
                | Rule::kw_velocity
                | Rule::kw_measured
                | Rule::kw_gain
                | Rule::kw_weight
                | Rule::kw_priority
                | Rule::kw_lower
                | Rule::kw_upper
                | Rule::kw_position
                | Rule::kw_margin
                | Rule::kw_in
                | Rule::kw_outside
                | Rule::kw_exit
                | Rule::kw_event
                | Rule::kw_initial
                | Rule::kw_base
                | Rule::kw_wrench
                | Rule::kw_stiffness
                | Rule::kw_axes
                | Rule::kw_tool
                | Rule::kw_mass
                | Rule::kw_com
                | Rule::kw_tare
                | Rule::kw_on
                | Rule::kw_friction
                | Rule::kw_touching
                | Rule::kw_radius
                | Rule::kw_sensor
                | Rule::kw_in_frame
                | Rule::kw_acceleration
                | Rule::kw_regularization
                | Rule::kw_when
        )
}

fn string_lit(p: Pair<Rule>) -> (String, Span) {
    let span = span_of(&p);
    let inner = p.into_inner().next().map_or("", |q| q.as_str());
    (inner.to_string(), span)
}

fn stmt(p: Pair<Rule>) -> Stmt {
    let span = span_of(&p);
    let rule = p.as_rule();
    let mut it = significant(p);
    let kind = match rule {
        Rule::robot_decl | Rule::model_decl => {
            let name = ident(take(&mut it));
            let (path, path_span) = string_lit(take(&mut it));
            if rule == Rule::robot_decl {
                let (mut base, mut initial) = (None, None);
                for clause in it {
                    let rule = clause.as_rule();
                    let value = significant(clause).next().map(expr);
                    match rule {
                        Rule::robot_base => base = value,
                        _ => initial = value,
                    }
                }
                StmtKind::Robot {
                    name,
                    path,
                    path_span,
                    base,
                    initial,
                }
            } else {
                StmtKind::Model {
                    name,
                    path,
                    path_span,
                }
            }
        }
        Rule::param_decl => StmtKind::Param {
            name: ident(take(&mut it)),
            value: expr(take(&mut it)),
        },
        Rule::const_decl => StmtKind::Const {
            name: ident(take(&mut it)),
            value: expr(take(&mut it)),
        },
        Rule::let_decl => {
            let name = ident(take(&mut it));
            let next = take(&mut it);
            if next.as_rule() == Rule::let_params {
                StmtKind::Function {
                    name,
                    params: next.into_inner().map(ident).collect(),
                    body: expr(take(&mut it)),
                }
            } else {
                StmtKind::Let {
                    name,
                    value: expr(next),
                }
            }
        }
        Rule::output_decl => StmtKind::Output {
            name: ident(take(&mut it)),
            value: expr(take(&mut it)),
        },
        Rule::duration_decl => StmtKind::Duration {
            value: expr(take(&mut it)),
        },
        Rule::input_decl => {
            let name = ident(take(&mut it));
            let t = take(&mut it);
            let ty_span = span_of(&t);
            let ty = match t.as_str() {
                "scalar" => TypeName::Scalar,
                "vector" => TypeName::Vector,
                "rotation" => TypeName::Rotation,
                "frame" => TypeName::Frame,
                "twist" => TypeName::Twist,
                _ => TypeName::Wrench,
            };
            let (mut default, mut velocity) = (None, None);
            for p in it {
                match p.as_rule() {
                    Rule::input_velocity => velocity = Some(span_of(&p)),
                    _ => default = Some(expr(p)),
                }
            }
            StmtKind::Input {
                name,
                ty,
                ty_span,
                default,
                velocity,
            }
        }
        Rule::feature_decl => {
            let name = ident(take(&mut it));
            let (mut size, mut init, mut weight) = (None, None, None);
            for q in it {
                match q.as_rule() {
                    Rule::array_size => size = q.into_inner().next().map(expr),
                    Rule::weight_clause => weight = significant(q).next().map(expr),
                    _ => init = Some(expr(q)),
                }
            }
            StmtKind::Feature {
                name,
                size,
                init,
                weight,
            }
        }
        Rule::constraint_decl => {
            let name = ident(take(&mut it));
            let k = take(&mut it);
            let kind_span = span_of(&k);
            let krule = k.as_rule();
            let mut kit = significant(k);
            let kind = match krule {
                Rule::error_kind => ConstraintKindAst::Error(expr(kit.next().expect("expr"))),
                Rule::velocity_kind => ConstraintKindAst::Velocity(expr(kit.next().expect("expr"))),
                Rule::wrench_kind => ConstraintKindAst::Wrench {
                    frame: expr(kit.next().expect("frame expr")),
                    measured: expr(kit.next().expect("measured expr")),
                },
                _ => ConstraintKindAst::Measurement {
                    model: expr(kit.next().expect("model expr")),
                    measured: expr(kit.next().expect("measured expr")),
                },
            };
            let clauses = it.map(clause).collect();
            StmtKind::Constraint {
                name,
                kind,
                kind_span,
                clauses,
            }
        }
        Rule::bound_decl => {
            let target = expr(take(&mut it));
            let iv = take(&mut it);
            let mut ii = iv.into_inner();
            StmtKind::Bound {
                target,
                lower: expr(ii.next().expect("lower")),
                upper: expr(ii.next().expect("upper")),
            }
        }
        Rule::limits_decl => {
            let clauses = it
                .map(|q| {
                    let span = span_of(&q);
                    let r = q.as_rule();
                    let v = significant(q).next().expect("clause value");
                    let node = match r {
                        Rule::limit_position => LimitClause::Position(v.as_str() == "on"),
                        Rule::limit_velocity => LimitClause::Velocity(v.as_str() == "on"),
                        Rule::limit_margin => LimitClause::Margin(expr(v)),
                        Rule::limit_acceleration if v.as_rule() == Rule::on_off => {
                            LimitClause::AccelerationRows(v.as_str() == "on")
                        }
                        Rule::limit_acceleration => LimitClause::Acceleration(expr(v)),
                        Rule::limit_regularization => LimitClause::Regularization(expr(v)),
                        _ => LimitClause::Gain(expr(v)),
                    };
                    Spanned { node, span }
                })
                .collect();
            StmtKind::Limits { clauses }
        }
        Rule::monitor_decl => {
            let name = ident(take(&mut it));
            let e = expr(take(&mut it));
            let cond = monitor_cond(take(&mut it));
            let a = take(&mut it);
            let action = match a.as_rule() {
                Rule::exit_action => MonitorActionAst::Exit,
                _ => MonitorActionAst::Event(significant(a).next().map(ident)),
            };
            StmtKind::Monitor {
                name,
                expr: e,
                cond,
                action,
            }
        }
        Rule::environment_decl => {
            let sh = take(&mut it);
            let srule = sh.as_rule();
            let mut si = significant(sh);
            let (a, b) = (
                expr(si.next().expect("first")),
                expr(si.next().expect("second")),
            );
            let shape = if srule == Rule::env_plane {
                EnvShapeAst::Plane {
                    normal: a,
                    offset: b,
                }
            } else {
                EnvShapeAst::Box { center: a, size: b }
            };
            let clauses = it
                .map(|q| {
                    let span = span_of(&q);
                    let r = q.as_rule();
                    let mut qi = significant(q).peekable();
                    let node = match r {
                        Rule::stiffness_clause => EnvClause::Stiffness(expr(qi.next().expect("k"))),
                        Rule::env_friction => EnvClause::Friction(expr(qi.next().expect("mu"))),
                        Rule::env_touching => EnvClause::Touching {
                            link: string_lit(qi.next().expect("link")),
                            radius: qi.next().map(expr),
                        },
                        _ => {
                            let channel = ident(qi.next().expect("channel"));
                            let mut link = None;
                            let mut tool = None;
                            for x in qi {
                                if x.as_rule() == Rule::string {
                                    link = Some(string_lit(x));
                                } else {
                                    let mut ti = significant(x);
                                    tool = Some((
                                        expr(ti.next().expect("mass")),
                                        expr(ti.next().expect("com")),
                                    ));
                                }
                            }
                            EnvClause::Sensor {
                                channel,
                                link,
                                tool,
                            }
                        }
                    };
                    Spanned { node, span }
                })
                .collect();
            StmtKind::Environment { shape, clauses }
        }
        Rule::phase_decl => {
            let mut final_span = None;
            let mut first = take(&mut it);
            if first.as_rule() == Rule::phase_final {
                final_span = Some(span_of(&first));
                first = take(&mut it);
            }
            StmtKind::Phase {
                name: ident(first),
                final_span,
                body: it.map(stmt).collect(),
            }
        }
        Rule::transition_decl => {
            let from = ident(take(&mut it));
            let to = ident(take(&mut it));
            let t = take(&mut it);
            let trigger = if t.as_rule() == Rule::transition_on {
                TransitionTrigger::On(ident(significant(t).next().expect("event name")))
            } else {
                let mut ti = significant(t);
                let e = expr(ti.next().expect("watched expression"));
                TransitionTrigger::When {
                    expr: Box::new(e),
                    cond: Box::new(monitor_cond(ti.next().expect("condition"))),
                }
            };
            StmtKind::Transition { from, to, trigger }
        }
        Rule::initial_phase_decl => StmtKind::InitialPhase {
            name: ident(take(&mut it)),
        },
        r => unreachable!("not a statement rule: {r:?}"),
    };
    Stmt { kind, span }
}

/// `< c`, `> c` or `outside [lo, hi]` of a monitor or a transition.
fn monitor_cond(c: Pair<Rule>) -> MonitorCond {
    match c.as_rule() {
        Rule::cond_lt => MonitorCond::Below(expr(c.into_inner().next().expect("e"))),
        Rule::cond_gt => MonitorCond::Above(expr(c.into_inner().next().expect("e"))),
        _ => {
            let iv = significant(c).next().expect("interval");
            let mut ii = iv.into_inner();
            MonitorCond::Outside(
                expr(ii.next().expect("lower")),
                expr(ii.next().expect("upper")),
            )
        }
    }
}

fn take<'i>(it: &mut impl Iterator<Item = Pair<'i, Rule>>) -> Pair<'i, Rule> {
    it.next().expect("grammar guarantees this child")
}

fn clause(p: Pair<Rule>) -> Spanned<Clause> {
    let span = span_of(&p);
    let r = p.as_rule();
    let node = match r {
        Rule::priority => {
            if p.as_str() == "hard" {
                Clause::Hard
            } else {
                Clause::Soft
            }
        }
        Rule::tare_clause => Clause::Tare(significant(p).next().map(ident)),
        Rule::axes_clause => Clause::Axes(significant(p).map(ident).collect()),
        Rule::tool_clause => {
            let mut it = significant(p);
            Clause::Tool {
                mass: expr(it.next().expect("mass")),
                com: expr(it.next().expect("com")),
            }
        }
        _ => {
            let e = expr(significant(p).next().expect("clause expression"));
            match r {
                Rule::target_eq => Clause::Equal(e),
                Rule::target_lower => Clause::Lower(e),
                Rule::target_upper => Clause::Upper(e),
                Rule::gain_clause => Clause::Gain(e),
                Rule::level_clause => Clause::Level(e),
                Rule::stiffness_clause => Clause::Stiffness(e),
                Rule::sensor_frame_clause => Clause::SensorFrame(e),
                _ => Clause::Weight(e),
            }
        }
    };
    Spanned { node, span }
}

/// The syntax tree of an expression. The recursion follows the nesting (bounded by
/// [`MAX_OPERATOR_DEPTH`] and the bracket limit); the stack grows on demand.
fn expr(p: Pair<Rule>) -> Expr {
    stacker::maybe_grow(128 * 1024, 4 * 1024 * 1024, || expr_node(p))
}

fn expr_node(p: Pair<Rule>) -> Expr {
    let span = span_of(&p);
    match p.as_rule() {
        Rule::expr | Rule::term => {
            let mut it = p.into_inner();
            let mut lhs = expr(it.next().expect("operand"));
            while let Some(op) = it.next() {
                let op_span = span_of(&op);
                let bop = match op.as_str() {
                    "+" => BinOp::Add,
                    "-" => BinOp::Sub,
                    "*" => BinOp::Mul,
                    _ => BinOp::Div,
                };
                let rhs = expr(it.next().expect("operand"));
                let s = lhs.span.join(rhs.span);
                lhs = Expr {
                    kind: ExprKind::Binary {
                        op: bop,
                        op_span,
                        lhs: Box::new(lhs),
                        rhs: Box::new(rhs),
                    },
                    span: s,
                };
            }
            lhs
        }
        Rule::unary => {
            let children: Vec<_> = p.into_inner().collect();
            let (negs, rest) = children.split_at(children.len() - 1);
            let mut e = expr(rest[0].clone());
            for n in negs.iter().rev() {
                let s = span_of(n).join(e.span);
                e = Expr {
                    kind: ExprKind::Neg(Box::new(e)),
                    span: s,
                };
            }
            e
        }
        Rule::power => {
            let mut it = p.into_inner();
            let base = expr(it.next().expect("base"));
            match it.next() {
                None => base,
                Some(exp) => {
                    let rhs = expr(exp);
                    let op_span = Span::new(base.span.end, rhs.span.start);
                    Expr {
                        kind: ExprKind::Binary {
                            op: BinOp::Pow,
                            op_span,
                            lhs: Box::new(base),
                            rhs: Box::new(rhs),
                        },
                        span,
                    }
                }
            }
        }
        Rule::postfix => {
            let mut it = p.into_inner();
            let mut e = expr(it.next().expect("atom"));
            for s in it {
                let sp = e.span.join(span_of(&s));
                let kind = match s.as_rule() {
                    Rule::method_call => {
                        let mut mi = s.into_inner();
                        let method = ident(mi.next().expect("method"));
                        let args = args(mi.next().expect("args"));
                        ExprKind::Method {
                            recv: Box::new(e),
                            method,
                            args,
                        }
                    }
                    Rule::field => ExprKind::Field {
                        base: Box::new(e),
                        field: ident(s.into_inner().next().expect("field")),
                    },
                    _ => ExprKind::Index {
                        base: Box::new(e),
                        index: Box::new(expr(s.into_inner().next().expect("index"))),
                    },
                };
                e = Expr { kind, span: sp };
            }
            e
        }
        Rule::number => Expr {
            // The grammar only admits decimal literals, which always parse; overflow is inf.
            kind: ExprKind::Number(p.as_str().parse().unwrap_or(f64::INFINITY)),
            span,
        },
        Rule::string => {
            let (s, span) = string_lit(p);
            Expr {
                kind: ExprKind::Str(s),
                span,
            }
        }
        Rule::ident => Expr {
            kind: ExprKind::Name(ident(p)),
            span,
        },
        Rule::call => {
            let mut it = p.into_inner();
            let func = ident(it.next().expect("name"));
            let args = args(it.next().expect("args"));
            Expr {
                kind: ExprKind::Call { func, args },
                span,
            }
        }
        Rule::array_lit => Expr {
            kind: ExprKind::Array(p.into_inner().map(expr).collect()),
            span,
        },
        Rule::paren => {
            let inner = expr(p.into_inner().next().expect("inner"));
            Expr {
                kind: inner.kind,
                span,
            }
        }
        r => unreachable!("not an expression rule: {r:?}"),
    }
}

fn args(p: Pair<Rule>) -> Vec<Expr> {
    p.into_inner().map(expr).collect()
}

/// The words that start a statement: the grammar's reserved `keyword`s, and `initial` and
/// `final` of `initial phase` and `final phase`.
pub(crate) const STATEMENT_KEYWORDS: &[&str] = &[
    "robot",
    "model",
    "param",
    "const",
    "input",
    "feature",
    "let",
    "constraint",
    "bound",
    "limits",
    "monitor",
    "output",
    "duration",
    "environment",
    "phase",
    "transition",
    "initial",
    "final",
];

/// How a monitor compares, in "expected ..." messages.
const MONITOR_COMPARISON: &str = "`<`, `>` or `outside`";

/// What a rule means to a task author, for "expected ..." messages.
fn rule_name(r: Rule) -> Option<&'static str> {
    Some(match r {
        Rule::expr | Rule::term | Rule::unary | Rule::power | Rule::postfix => "an expression",
        Rule::number => "a number",
        Rule::string => "a quoted string",
        Rule::ident | Rule::call => "a name",
        Rule::array_lit => "an array `[...]`",
        Rule::paren => "`(`",
        Rule::add_op | Rule::mul_op => "an operator",
        Rule::neg => "`-`",
        Rule::type_name => "a type (scalar, vector, rotation, frame, twist, wrench)",
        r if is_declaration_keyword(r) => "a declaration (let, constraint, feature, ...)",
        Rule::EOI => "the end of the file",
        Rule::constraint_kind
        | Rule::error_kind
        | Rule::velocity_kind
        | Rule::measure_kind
        | Rule::wrench_kind
        | Rule::kw_wrench => "a constraint kind (error, velocity or model ... measured ...)",
        Rule::kw_error | Rule::kw_velocity => {
            "a constraint kind (error, velocity or model ... measured ...)"
        }
        Rule::target_eq
        | Rule::target_lower
        | Rule::target_upper
        | Rule::gain_clause
        | Rule::weight_clause
        | Rule::priority
        | Rule::level_clause
        | Rule::stiffness_clause
        | Rule::sensor_frame_clause
        | Rule::axes_clause
        | Rule::tool_clause
        | Rule::tare_clause
        | Rule::kw_stiffness
        | Rule::kw_axes
        | Rule::kw_tool
        | Rule::kw_mass
        | Rule::kw_com
        | Rule::kw_tare
        | Rule::kw_in_frame => {
            "a constraint clause (= target, target_lower, target_upper, gain, weight, hard, soft, priority)"
        }
        Rule::kw_lower | Rule::kw_upper | Rule::kw_gain | Rule::kw_weight | Rule::kw_priority => {
            "a constraint clause (= target, target_lower, target_upper, gain, weight, hard, soft, priority)"
        }
        Rule::kw_urdf => "`urdf(\"file.urdf\")`",
        Rule::kw_load => "`load(\"model.json\")`",
        Rule::kw_measured => "`measured`",
        Rule::kw_in => "`in`",
        Rule::robot_initial | Rule::kw_initial => "`initial [q1, q2, ...]`",
        Rule::robot_base | Rule::kw_base => "`base frame(...)`",
        Rule::kw_outside => "`outside`",
        Rule::interval => "an interval `[lower, upper]`",
        Rule::cond_lt | Rule::cond_gt | Rule::monitor_cond => MONITOR_COMPARISON,
        Rule::exit_action | Rule::event_action | Rule::kw_exit | Rule::kw_event | Rule::action => {
            "`exit` or `event`"
        }
        Rule::limit_position | Rule::limit_velocity | Rule::limit_margin | Rule::limit_gain => {
            "a limits clause (position on|off, velocity on|off, margin, gain)"
        }
        Rule::on_off => "`on` or `off`",
        Rule::transition_when | Rule::transition_on | Rule::kw_when => {
            "`when <condition>` or `on <event>`"
        }
        Rule::phase_stmt => "a phase declaration (let, constraint, monitor, output)",
        Rule::array_size => "`[size]`",
        Rule::method_call | Rule::field => "`.`",
        Rule::index => "`[`",
        _ => return None,
    })
}

fn syntax_error(source: &str, e: pest::error::Error<Rule>) -> Diagnostic {
    let pos = match e.location {
        pest::error::InputLocation::Pos(p) => p,
        pest::error::InputLocation::Span((s, _)) => s,
    };
    if let Some(d) = missing_punctuation(source, &e, pos) {
        return d;
    }
    let mut wanted: BTreeSet<String> = BTreeSet::new();
    let pos_at = pos;
    if let Some(attempts) = e.parse_attempts().filter(|a| a.max_position == pos) {
        for t in attempts.expected_tokens() {
            // Only punctuation tokens: keywords are covered by the rule names.
            let token = t.to_string();
            if !token.is_empty() && token.chars().all(|c| c.is_ascii_punctuation()) {
                wanted.insert(format!("`{token}`"));
            }
        }
    }
    if let pest::error::ErrorVariant::ParsingError { positives, .. } = &e.variant {
        for r in positives {
            if let Some(n) = rule_name(*r) {
                wanted.insert(n.to_string());
            }
        }
    }
    // Tokens that would merely continue what is already there (comments, operators,
    // postfix accessors) are noise next to what is actually missing.
    for t in [
        "`#`", "`//`", "`+`", "`-`", "`*`", "`/`", "`^`", "`.`", "`[`",
    ] {
        wanted.remove(t);
    }
    if wanted.len() > 1 {
        wanted.remove("an operator");
    }
    // A monitor's comparison is named as a whole; its tokens alone would repeat it.
    let in_monitor = wanted.contains(MONITOR_COMPARISON);
    if in_monitor {
        // `(` would make the name before it a call: not what a monitor's author is after.
        for t in ["`<`", "`>`", "`outside`", "`(`"] {
            wanted.remove(t);
        }
    }
    if wanted.iter().any(|w| w.starts_with("a constraint clause")) {
        wanted.remove("`=`");
        wanted.remove("`;`");
    }
    if wanted.contains("an expression") {
        for t in [
            "`\"`",
            "`(`",
            "`_`",
            "a name",
            "a number",
            "a quoted string",
            "an array `[...]`",
            "`(`",
        ] {
            wanted.remove(t);
        }
    }
    if wanted.contains("a name") {
        wanted.remove("`_`");
    }
    let mut items: Vec<String> = wanted.into_iter().collect();
    // Broad categories ("an expression") first, then punctuation.
    items.sort_by_key(|s| (!s.starts_with('a'), s.clone()));
    let expected = match items.len() {
        0 => "something else".to_string(),
        1 => items[0].clone(),
        _ => {
            let (last, rest) = items.split_last().expect("non-empty");
            format!("{} or {}", rest.join(", "), last)
        }
    };
    let at = pos_at.min(source.len());
    let found = found_text(source, at);
    let found_msg = if found.is_empty() {
        "the end of the file".to_string()
    } else {
        format!("`{found}`")
    };
    // When the offending token is on a later line, point just after the last good token:
    // that is where the missing piece belongs.
    let prev_end = source[..at].trim_end().len();
    let mut d = if source[prev_end..at].contains('\n') && !expected.starts_with("a declaration") {
        Diagnostic::new(
            Code::Syntax,
            format!("syntax error: expected {expected}, found {found_msg}"),
            Span::new(prev_end, prev_end),
            format!("expected {expected} after this"),
        )
    } else {
        let end = (at + found.len().max(1)).min(source.len());
        Diagnostic::new(
            Code::Syntax,
            format!("syntax error: expected {expected}"),
            Span::new(at, end.max(at)),
            format!("found {found_msg}"),
        )
    };
    let line_start = source[..at].rfind('\n').map_or(0, |i| i + 1);
    let line_end = source[at..].find('\n').map_or(source.len(), |i| at + i);
    let quotes_before = source[line_start..at].matches('"').count();
    let unterminated = quotes_before % 2 == 1
        || (source[at..].starts_with('"') && !source[at + 1..line_end].contains('"'));
    if unterminated {
        let q = if quotes_before % 2 == 1 {
            line_start + source[line_start..at].rfind('"').unwrap_or(0)
        } else {
            at
        };
        d = Diagnostic::new(
            Code::Syntax,
            "syntax error: unterminated string",
            Span::new(q, at.max(q + 1)),
            "this string has no closing `\"`",
        );
    }
    if let Some(h) = syntax_hint(source, at, in_monitor).or_else(|| phase_body_hint(source, at)) {
        d = d.with_help(h);
    }
    d
}

/// A declaration that stopped at a missing `:` or `=` right after its name, e.g.
/// `constraint reach error ...`. pest reports such a failure at the start of the statement
/// (only rules are positions there; the literal after the name is a token), which would read
/// "expected a declaration" while pointing at one. Its token attempts go further: use them.
fn missing_punctuation(
    source: &str,
    e: &pest::error::Error<Rule>,
    pos: usize,
) -> Option<Diagnostic> {
    let attempts = e.parse_attempts()?;
    let at = attempts.max_position;
    if at <= pos || at > source.len() {
        return None;
    }
    let tokens: Vec<String> = attempts
        .expected_tokens()
        .iter()
        .map(|t| t.to_string())
        .filter(|t| !matches!(t.as_str(), " " | "\t" | "\r" | "\n" | "#" | "//"))
        .collect();
    if !matches!(tokens.as_slice(), [t] if t == ":" || t == "=") {
        return None;
    }
    let [token] = tokens.as_slice() else {
        return None;
    };
    let declaration = attempts.call_stacks().iter().find_map(|c| {
        [c.deepest.get_rule().copied(), c.parent]
            .into_iter()
            .flatten()
            .find_map(declaration_keyword)
    })?;
    // The name is the last word before the failure.
    let before = source[..at].trim_end();
    let name_start = before
        .rfind(|c: char| !(c.is_alphanumeric() || c == '_'))
        .map_or(0, |i| i + 1);
    let name = &before[name_start..];
    // Only `KEYWORD NAME` may stand between the statement's start and the failure.
    let words: Vec<&str> = source[pos..at].split_whitespace().collect();
    if name.is_empty() || words != [declaration, name] {
        return None;
    }
    let found = found_text(source, at);
    let found_msg = if found.is_empty() {
        "the end of the file".to_string()
    } else {
        format!("`{found}`")
    };
    let example = match declaration {
        "constraint" => format!("constraint {name}: error ..."),
        "monitor" => format!("monitor {name}: EXPR < VALUE => exit"),
        "input" => {
            let types = ["scalar", "vector", "rotation", "frame", "twist", "wrench"];
            let ty = types.iter().find(|t| **t == found).unwrap_or(&"frame");
            format!("input {name}: {ty}")
        }
        "robot" => format!("robot {name} = urdf(\"arm.urdf\")"),
        "model" => format!("model {name} = load(\"model.json\")"),
        "let" => format!("let {name} = ..."),
        other => format!("{other} {name} = ..."),
    };
    Some(
        Diagnostic::new(
            Code::Syntax,
            format!("syntax error: expected `{token}` after the {declaration} name `{name}`, found {found_msg}"),
            Span::new(before.len(), before.len()),
            format!("`{token}` is missing here"),
        )
        .with_help(format!("write `{example}`")),
    )
}

/// The keyword of a declaration rule that takes a name and then `:` or `=`.
fn declaration_keyword(rule: Rule) -> Option<&'static str> {
    Some(match rule {
        Rule::constraint_decl => "constraint",
        Rule::monitor_decl => "monitor",
        Rule::input_decl => "input",
        Rule::robot_decl => "robot",
        Rule::model_decl => "model",
        Rule::param_decl => "param",
        Rule::const_decl => "const",
        Rule::let_decl => "let",
        Rule::output_decl => "output",
        _ => return None,
    })
}

/// A declaration a phase body cannot hold, written inside one (an unclosed `{` before it).
fn phase_body_hint(source: &str, at: usize) -> Option<String> {
    let before = &source[..at];
    let code: String = before
        .lines()
        .map(|l| l.split('#').next().unwrap_or(""))
        .collect();
    if code.matches('{').count() <= code.matches('}').count() {
        return None;
    }
    let word: String = source[at..]
        .trim_start()
        .chars()
        .take_while(|c| c.is_alphanumeric() || *c == '_')
        .collect();
    // What a phase body cannot hold: every statement but its own four kinds.
    let common_only = STATEMENT_KEYWORDS.contains(&word.as_str())
        && !matches!(word.as_str(), "let" | "constraint" | "monitor" | "output");
    common_only.then(|| {
        format!(
            "a phase holds only let, constraint, monitor and output declarations; write `{word}` outside the phase (it is then common to all phases)"
        )
    })
}

/// The token at `at`, for "found ..." labels.
fn found_text(source: &str, at: usize) -> String {
    let rest = &source[at..];
    let rest = rest.trim_start_matches([' ', '\t']);
    let Some(c) = rest.chars().next() else {
        return String::new();
    };
    if c == '\n' || c == '\r' {
        return "end of line".into();
    }
    if c.is_alphanumeric() || c == '_' {
        rest.chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_' || *c == '.')
            .collect()
    } else {
        c.to_string()
    }
}

/// Targeted advice for frequent slips.
fn syntax_hint(source: &str, at: usize, in_monitor: bool) -> Option<String> {
    let rest = source[at..].trim_start();
    let word: String = rest
        .chars()
        .take_while(|c| c.is_alphanumeric() || *c == '_')
        .collect();
    let reserved = STATEMENT_KEYWORDS;
    if reserved.contains(&word.as_str()) {
        let before = source[..at].trim_end();
        if before.ends_with("let")
            || before.ends_with("const")
            || before.ends_with("param")
            || before.ends_with("feature")
            || before.ends_with("output")
            || before.ends_with("input")
            || before.ends_with("constraint")
            || before.ends_with("monitor")
        {
            return Some(format!("`{word}` is a reserved word; choose another name"));
        }
    }
    if !reserved.contains(&word.as_str()) && source[..at].trim_end().is_empty()
        || source[..at]
            .trim_end()
            .ends_with(|c: char| c.is_ascii_alphanumeric() || c == ')' || c == ']')
    {
        let clause_words = [
            "gain",
            "weight",
            "target_lower",
            "target_upper",
            "hard",
            "soft",
            "velocity",
            "error",
            "measured",
            "position",
            "margin",
            "exit",
            "event",
            "initial",
            "outside",
        ];
        let all = reserved.iter().chain(clause_words.iter()).copied();
        if let Some(h) = super::diagnostic::did_you_mean(&word, all) {
            if word.len() >= 3 {
                return Some(h);
            }
        }
    }
    if in_monitor && rest.starts_with('=') {
        return Some(
            "a monitor's condition is `<`, `>` or `outside [lower, upper]`; for equality, compare \
             the difference with a tolerance: `abs(a - b) < 1e-6`"
                .into(),
        );
    }
    if rest.starts_with("==") {
        return Some("a target is written with a single `=`".into());
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn precedence_of_operators() {
        let f = parse("let a = 1 + 2 * -3 ^ 2").unwrap();
        let StmtKind::Let { value, .. } = &f.stmts[0].kind else {
            panic!("not a let")
        };
        // 1 + (2 * (-(3 ^ 2)))
        let ExprKind::Binary {
            op: BinOp::Add,
            rhs,
            ..
        } = &value.kind
        else {
            panic!("top is not +")
        };
        let ExprKind::Binary {
            op: BinOp::Mul,
            rhs,
            ..
        } = &rhs.kind
        else {
            panic!("not *")
        };
        let ExprKind::Neg(inner) = &rhs.kind else {
            panic!("not neg")
        };
        assert!(matches!(
            inner.kind,
            ExprKind::Binary { op: BinOp::Pow, .. }
        ));
    }

    #[test]
    fn spans_point_at_source() {
        let src = "let abc = foo(1, 2)";
        let f = parse(src).unwrap();
        let StmtKind::Let { name, value } = &f.stmts[0].kind else {
            panic!()
        };
        assert_eq!(&src[name.span.start..name.span.end], "abc");
        assert_eq!(&src[value.span.start..value.span.end], "foo(1, 2)");
    }

    #[test]
    fn reserved_word_is_not_a_name() {
        let e = parse("let let = 3").unwrap_err();
        assert!(e[0].message.contains("expected a name"), "{:?}", e[0]);
    }

    #[test]
    fn missing_paren_message_is_readable() {
        let e = parse("let a = sin(1").unwrap_err();
        assert!(e[0].message.contains("`)`"), "{}", e[0].message);
        assert!(!e[0].message.contains("Rule"), "{}", e[0].message);
    }
}
