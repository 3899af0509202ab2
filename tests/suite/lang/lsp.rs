//! `tasl lsp` over stdio, as an editor speaks to it: initialize, open a file with an error,
//! fix it, hover, go to definition, shut down.

use serde_json::{json, Value};
use std::io::{BufRead, BufReader, Read, Write};
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::time::Duration;

fn send(stdin: &mut impl Write, message: &Value) {
    let body = message.to_string();
    write!(stdin, "Content-Length: {}\r\n\r\n{body}", body.len()).unwrap();
    stdin.flush().unwrap();
}

/// Reads framed messages on a thread, so that a silent server fails the test, not hangs it.
fn reader(stdout: std::process::ChildStdout) -> mpsc::Receiver<Value> {
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let mut r = BufReader::new(stdout);
        loop {
            let mut length = 0usize;
            loop {
                let mut line = String::new();
                if r.read_line(&mut line).unwrap_or(0) == 0 {
                    return;
                }
                let line = line.trim_end();
                if line.is_empty() {
                    break;
                }
                if let Some(n) = line.strip_prefix("Content-Length: ") {
                    length = n.parse().unwrap();
                }
            }
            let mut body = vec![0; length];
            r.read_exact(&mut body).unwrap();
            if tx.send(serde_json::from_slice(&body).unwrap()).is_err() {
                return;
            }
        }
    });
    rx
}

/// The next message with this id (a response) or this method (a notification).
fn next(rx: &mpsc::Receiver<Value>, want: &str) -> Value {
    loop {
        let m = rx
            .recv_timeout(Duration::from_secs(20))
            .unwrap_or_else(|_| panic!("no `{want}` from tasl lsp"));
        let id = m["id"].as_u64();
        if (id.is_some() && id == want.parse::<u64>().ok()) || m["method"] == want {
            return m;
        }
    }
}

#[test]
fn the_language_server_answers_diagnostics_hover_and_definition() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("t.task");
    let uri = format!("file://{}", file.display());
    let mut child = Command::new(env!("CARGO_BIN_EXE_tasl"))
        .arg("lsp")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdin = child.stdin.take().unwrap();
    let rx = reader(child.stdout.take().unwrap());

    send(
        &mut stdin,
        &json!({"jsonrpc": "2.0", "id": 1, "method": "initialize",
        "params": {"capabilities": {}, "processId": null, "rootUri": null}}),
    );
    let init = next(&rx, "1");
    assert_eq!(
        init["result"]["capabilities"]["hoverProvider"], true,
        "{init}"
    );
    assert_eq!(
        init["result"]["capabilities"]["definitionProvider"], true,
        "{init}"
    );
    send(
        &mut stdin,
        &json!({"jsonrpc": "2.0", "method": "initialized", "params": {}}),
    );

    // An undefined name: one error, at its place.
    let bad = "feature s = 0\nconstraint c: error s - speed gain 2\n";
    send(
        &mut stdin,
        &json!({"jsonrpc": "2.0", "method": "textDocument/didOpen",
        "params": {"textDocument": {"uri": uri, "languageId": "tasl", "version": 1, "text": bad}}}),
    );
    let d = next(&rx, "textDocument/publishDiagnostics");
    let items = d["params"]["diagnostics"].as_array().unwrap();
    assert_eq!(items.len(), 1, "{d}");
    assert_eq!(items[0]["severity"], 1, "{d}");
    assert!(
        items[0]["message"].as_str().unwrap().contains("speed"),
        "{d}"
    );
    let col = bad.lines().nth(1).unwrap().find("speed").unwrap();
    assert_eq!(
        items[0]["range"]["start"],
        json!({"line": 1, "character": col}),
        "{d}"
    );

    // Fixed: no diagnostics.
    let good = "feature s = 0\nlet target = vector(1, 2, 3)\nconstraint c: error s - norm(target) gain 2\n";
    send(
        &mut stdin,
        &json!({"jsonrpc": "2.0", "method": "textDocument/didChange",
        "params": {"textDocument": {"uri": uri, "version": 2},
                   "contentChanges": [{"text": good}]}}),
    );
    let d = next(&rx, "textDocument/publishDiagnostics");
    assert_eq!(d["params"]["diagnostics"], json!([]), "{d}");

    // Hover on `target` where it is used: its declaration and inferred type.
    let use_col = good.lines().nth(2).unwrap().find("target").unwrap() + 2;
    send(
        &mut stdin,
        &json!({"jsonrpc": "2.0", "id": 2, "method": "textDocument/hover",
        "params": {"textDocument": {"uri": uri}, "position": {"line": 2, "character": use_col}}}),
    );
    let h = next(&rx, "2");
    let text = h["result"]["contents"]["value"]
        .as_str()
        .unwrap_or_default()
        .to_string();
    assert!(text.contains("**target**: `vector` (let)"), "{h}");
    // Hover on a built-in: its signature.
    let norm_col = good.lines().nth(2).unwrap().find("norm").unwrap();
    send(
        &mut stdin,
        &json!({"jsonrpc": "2.0", "id": 3, "method": "textDocument/hover",
        "params": {"textDocument": {"uri": uri}, "position": {"line": 2, "character": norm_col}}}),
    );
    let h = next(&rx, "3");
    assert!(
        h["result"]["contents"]["value"]
            .as_str()
            .unwrap()
            .contains("built-in"),
        "{h}"
    );

    // Go to definition: the `let` on line 1.
    send(
        &mut stdin,
        &json!({"jsonrpc": "2.0", "id": 4, "method": "textDocument/definition",
        "params": {"textDocument": {"uri": uri}, "position": {"line": 2, "character": use_col}}}),
    );
    let g = next(&rx, "4");
    assert_eq!(g["result"]["uri"], uri, "{g}");
    assert_eq!(
        g["result"]["range"],
        json!({"start": {"line": 1, "character": 4}, "end": {"line": 1, "character": 10}}),
        "{g}"
    );

    send(
        &mut stdin,
        &json!({"jsonrpc": "2.0", "id": 5, "method": "shutdown", "params": null}),
    );
    next(&rx, "5");
    send(
        &mut stdin,
        &json!({"jsonrpc": "2.0", "method": "exit", "params": null}),
    );
    drop(stdin);
    let status = child.wait().unwrap();
    assert!(status.success(), "{status}");
}
