//! `tasl lsp`: a language server for `.task` files over stdio.
//!
//! Diagnostics as you type (the checker's errors and warnings, published on open and on each
//! change), hover (a name's declaration and inferred type, a built-in's signature, or the
//! type of the expression under the cursor) and go to definition. The answers come from [`tasl::lang::service`]; this module is the protocol.

use lsp_server::{Connection, Message, Notification, Request, Response};
use lsp_types::notification::{
    DidChangeTextDocument, DidCloseTextDocument, DidOpenTextDocument, Notification as _,
    PublishDiagnostics,
};
use lsp_types::request::{GotoDefinition, HoverRequest, Request as _};
use lsp_types::{
    Diagnostic as LspDiagnostic, DiagnosticSeverity, GotoDefinitionResponse, Hover, HoverContents,
    HoverProviderCapability, Location, MarkupContent, MarkupKind, OneOf, Position,
    PublishDiagnosticsParams, Range, ServerCapabilities, TextDocumentSyncCapability,
    TextDocumentSyncKind, Uri,
};
use std::collections::HashMap;
use std::path::PathBuf;
use std::process::ExitCode;
use tasl::lang::{service, Severity};

/// Runs the server until the client asks it to exit.
pub fn run() -> ExitCode {
    match serve() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("tasl lsp: {e}");
            ExitCode::FAILURE
        }
    }
}

fn serve() -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
    let (connection, io_threads) = Connection::stdio();
    let capabilities = ServerCapabilities {
        text_document_sync: Some(TextDocumentSyncCapability::Kind(TextDocumentSyncKind::FULL)),
        hover_provider: Some(HoverProviderCapability::Simple(true)),
        definition_provider: Some(OneOf::Left(true)),
        ..Default::default()
    };
    connection.initialize(serde_json::to_value(capabilities)?)?;
    let mut documents: HashMap<String, String> = HashMap::new();
    for message in &connection.receiver {
        match message {
            Message::Request(request) => {
                if connection.handle_shutdown(&request)? {
                    break;
                }
                let response = answer(&documents, request);
                connection.sender.send(Message::Response(response))?;
            }
            Message::Notification(n) => {
                if let Some(uri) = update(&mut documents, n) {
                    let params = publish(&uri, documents.get(uri.as_str()));
                    connection
                        .sender
                        .send(Message::Notification(Notification::new(
                            PublishDiagnostics::METHOD.to_string(),
                            params,
                        )))?;
                }
            }
            Message::Response(_) => {}
        }
    }
    // The writer thread ends when the last sender is gone.
    drop(connection);
    io_threads.join()?;
    Ok(())
}

/// Applies an open, change or close; returns the document whose diagnostics changed.
fn update(documents: &mut HashMap<String, String>, n: Notification) -> Option<Uri> {
    match n.method.as_str() {
        DidOpenTextDocument::METHOD => {
            let p: lsp_types::DidOpenTextDocumentParams = serde_json::from_value(n.params).ok()?;
            let uri = p.text_document.uri;
            documents.insert(uri.as_str().to_string(), p.text_document.text);
            Some(uri)
        }
        DidChangeTextDocument::METHOD => {
            let p: lsp_types::DidChangeTextDocumentParams =
                serde_json::from_value(n.params).ok()?;
            // Full synchronization: the last change is the whole text.
            let text = p.content_changes.into_iter().last()?.text;
            let uri = p.text_document.uri;
            documents.insert(uri.as_str().to_string(), text);
            Some(uri)
        }
        DidCloseTextDocument::METHOD => {
            let p: lsp_types::DidCloseTextDocumentParams = serde_json::from_value(n.params).ok()?;
            documents.remove(p.text_document.uri.as_str());
            None
        }
        _ => None,
    }
}

/// The diagnostics of a document, as a `publishDiagnostics` notification's parameters.
fn publish(uri: &Uri, text: Option<&String>) -> PublishDiagnosticsParams {
    let diagnostics = text.map_or_else(Vec::new, |text| {
        service::diagnostics(&path_of(uri), text)
            .into_iter()
            .map(|d| {
                let span = d.span.map_or((0, 0), |s| (s.start, s.end));
                let mut message = d.message.clone();
                for extra in d.notes.iter().chain(d.help.iter()) {
                    message.push('\n');
                    message.push_str(extra);
                }
                LspDiagnostic {
                    range: Range::new(position(text, span.0), position(text, span.1)),
                    severity: Some(match d.severity {
                        Severity::Error => DiagnosticSeverity::ERROR,
                        Severity::Warning => DiagnosticSeverity::WARNING,
                        Severity::Note => DiagnosticSeverity::INFORMATION,
                    }),
                    code: Some(lsp_types::NumberOrString::String(d.code.to_string())),
                    source: Some("tasl".into()),
                    message,
                    ..Default::default()
                }
            })
            .collect()
    });
    PublishDiagnosticsParams::new(uri.clone(), diagnostics, None)
}

/// The answer to a hover or definition request (an empty result for what it does not know).
fn answer(documents: &HashMap<String, String>, request: Request) -> Response {
    let id = request.id.clone();
    let located = |params: lsp_types::TextDocumentPositionParams| {
        let uri = params.text_document.uri;
        let text = documents.get(uri.as_str())?.clone();
        let at = offset(&text, params.position);
        Some((uri, text, at))
    };
    let result = match request.method.as_str() {
        HoverRequest::METHOD => serde_json::from_value::<lsp_types::HoverParams>(request.params)
            .ok()
            .and_then(|p| located(p.text_document_position_params))
            .and_then(|(uri, text, at)| service::hover(&path_of(&uri), &text, at))
            .map(|markdown| {
                serde_json::to_value(Hover {
                    contents: HoverContents::Markup(MarkupContent {
                        kind: MarkupKind::Markdown,
                        value: markdown,
                    }),
                    range: None,
                })
            }),
        GotoDefinition::METHOD => {
            serde_json::from_value::<lsp_types::GotoDefinitionParams>(request.params)
                .ok()
                .and_then(|p| located(p.text_document_position_params))
                .and_then(|(uri, text, at)| {
                    let span = service::definition(&text, at)?;
                    let range = Range::new(position(&text, span.start), position(&text, span.end));
                    Some(serde_json::to_value(GotoDefinitionResponse::Scalar(
                        Location::new(uri, range),
                    )))
                })
        }
        _ => {
            return Response::new_err(
                id,
                lsp_server::ErrorCode::MethodNotFound as i32,
                format!("tasl lsp does not answer {}", request.method),
            )
        }
    };
    match result {
        Some(Ok(value)) => Response::new_ok(id, value),
        _ => Response::new_ok(id, serde_json::Value::Null),
    }
}

/// The file a `file://` URI names (percent escapes decoded); other schemes give their path.
fn path_of(uri: &Uri) -> PathBuf {
    let raw = uri.path().as_str();
    let bytes = raw.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        let hex = |b: u8| (b as char).to_digit(16);
        if bytes[i] == b'%' && i + 2 < bytes.len() {
            if let (Some(h), Some(l)) = (hex(bytes[i + 1]), hex(bytes[i + 2])) {
                out.push((h * 16 + l) as u8);
                i += 3;
                continue;
            }
        }
        out.push(bytes[i]);
        i += 1;
    }
    PathBuf::from(String::from_utf8_lossy(&out).into_owned())
}

/// Byte offset → LSP position (0-based line, UTF-16 column).
fn position(text: &str, at: usize) -> Position {
    let at = at.min(text.len());
    let before = &text[..at];
    let line = before.matches('\n').count();
    let start = before.rfind('\n').map_or(0, |i| i + 1);
    let column: usize = text[start..at].chars().map(char::len_utf16).sum();
    Position::new(line as u32, column as u32)
}

/// LSP position → byte offset (clamped to the line and the text).
fn offset(text: &str, p: Position) -> usize {
    let mut start = 0;
    for _ in 0..p.line {
        match text[start..].find('\n') {
            Some(i) => start += i + 1,
            None => return text.len(),
        }
    }
    let line_end = text[start..].find('\n').map_or(text.len(), |i| start + i);
    let mut units = 0;
    for (i, c) in text[start..line_end].char_indices() {
        if units >= p.character as usize {
            return start + i;
        }
        units += c.len_utf16();
    }
    line_end
}
