//! The subset of xacro that real robot description files need, expanded to plain URDF text
//! before the URDF reader sees it.
//!
//! Supported:
//! - `<xacro:arg name="x" default="…"/>` and `$(arg x)` (values given to [`expand`] win over the
//!   defaults);
//! - `<xacro:property name="x" value="…"/>` (also `default="…"`, which keeps an earlier value)
//!   and block properties (`<xacro:property name="b"><origin …/></xacro:property>`, inserted with
//!   `<xacro:insert_block name="b"/>`); values are evaluated where they are used, as xacro does;
//! - `${…}` in attributes and text: numbers, properties, `pi`, `True`/`False`, quoted strings,
//!   `+ - * /` (true division, as in Python) and parentheses; `$${` is a literal `${`;
//! - `<xacro:include filename="…"/>` of a file relative to the including one; a `$(find pkg)/…`
//!   or `package://pkg/…` file is taken from beside the including file (no ROS package path
//!   here), else the error says so. Elsewhere `$(find pkg)` becomes `package://pkg` (a mesh
//!   reference that 2D simulation never opens);
//! - `<xacro:if value="…">` / `<xacro:unless value="…">`.
//!
//! Everything else (macros and macro calls, `$(eval …)`, `$(env …)`, function calls, comparisons
//! and the other Python operators) is an [`InputError`] naming the file and the construct.

use crate::error::{InputError, InputResult};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// The xacro namespace URIs in use.
pub const XACRO_NAMESPACES: &[&str] = &["http://ros.org/wiki/xacro", "http://www.ros.org/wiki/xacro"];
const XML_NAMESPACE: &str = "http://www.w3.org/XML/1998/namespace";

/// Longest chain of properties evaluated through each other (a cycle ends here).
pub use crate::limits::MAX_XACRO_EVAL_DEPTH as MAX_EVAL_DEPTH;
/// Deepest include nesting (a cycle ends here).
pub use crate::limits::MAX_XACRO_INCLUDE_DEPTH as MAX_INCLUDE_DEPTH;
/// Largest expanded document (bytes).
pub use crate::limits::MAX_XACRO_OUTPUT as MAX_OUTPUT;
/// Largest single substituted value (bytes).
pub use crate::limits::MAX_XACRO_VALUE as MAX_VALUE;

const SUBSET: &str =
    "the supported xacro subset is args, properties, ${} arithmetic, include, if/unless and insert_block";

/// Does this description need expanding (xacro namespace, `${…}` or `$(…)`)?
pub fn uses_xacro(text: &str) -> bool {
    XACRO_NAMESPACES.iter().any(|ns| text.contains(ns)) || text.contains("${") || text.contains("$(")
}

/// Expands xacro text to plain URDF. `path` is the file the text came from: includes are
/// resolved against its folder and errors name it (or the included file at fault). `args`
/// set `xacro:arg` values.
pub fn expand(path: &Path, text: &str, args: &[(String, String)]) -> InputResult<String> {
    let doc = super::urdf::parse_xml(path, text)?;
    expand_document(path, &doc, args)
}

/// [`expand`] on a parsed document.
pub(crate) fn expand_document(
    path: &Path,
    doc: &roxmltree::Document,
    args: &[(String, String)],
) -> InputResult<String> {
    let mut x = Expander {
        args: args.iter().cloned().collect(),
        arg_defaults: HashMap::new(),
        props: HashMap::new(),
        out: String::with_capacity(doc.input_text().len()),
        include_depth: 0,
        eval_stack: Vec::new(),
    };
    x.element(doc.root_element(), path, true)?;
    Ok(x.out)
}

enum Prop {
    /// A `value`, evaluated where it is used.
    Text { raw: String, file: PathBuf },
    /// A block's children as XML text (inside a wrapper declaring the xacro namespace).
    Block { xml: String, file: PathBuf },
}

struct Expander {
    args: HashMap<String, String>,
    arg_defaults: HashMap<String, String>,
    props: HashMap<String, Prop>,
    out: String,
    include_depth: usize,
    eval_stack: Vec<String>,
}

fn is_xacro(n: &roxmltree::Node) -> bool {
    n.tag_name().namespace().is_some_and(|u| XACRO_NAMESPACES.contains(&u))
}

fn escape_into(out: &mut String, s: &str, attr: bool) {
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' if attr => out.push_str("&quot;"),
            _ => out.push(c),
        }
    }
}

fn qualified(n: &roxmltree::Node, name: &str, ns: Option<&str>) -> String {
    match ns.and_then(|u| n.lookup_prefix(u)) {
        Some(p) if !p.is_empty() => format!("{p}:{name}"),
        _ => name.to_string(),
    }
}

/// A value of a `${…}` expression.
#[derive(Clone, Debug, PartialEq)]
enum Value {
    Int(i64),
    Float(f64),
    Str(String),
    Bool(bool),
}

/// Python's `repr` of a float, near enough for URDF readers.
fn py_float(v: f64) -> String {
    if v.is_nan() {
        "nan".into()
    } else if v.is_infinite() {
        if v > 0.0 { "inf" } else { "-inf" }.into()
    } else if v == v.trunc() && v.abs() < 1e16 {
        format!("{v:.1}")
    } else if v != 0.0 && !(1e-4..1e16).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

impl Value {
    fn text(&self) -> String {
        match self {
            Value::Int(i) => i.to_string(),
            Value::Float(f) => py_float(*f),
            Value::Str(s) => s.clone(),
            Value::Bool(b) => if *b { "True" } else { "False" }.into(),
        }
    }

    /// A property's evaluated text as xacro reads it: an int, else a float, else text.
    fn from_text(s: String) -> Value {
        let t = s.trim();
        if let Ok(i) = t.parse::<i64>() {
            return Value::Int(i);
        }
        if !t.is_empty() && t.chars().all(|c| c.is_ascii_digit() || "+-.eE".contains(c)) {
            if let Ok(f) = t.parse::<f64>() {
                return Value::Float(f);
            }
        }
        Value::Str(s)
    }

    fn number(&self) -> Option<f64> {
        match *self {
            Value::Int(i) => Some(i as f64),
            Value::Float(f) => Some(f),
            Value::Bool(b) => Some(b as i64 as f64),
            Value::Str(_) => None,
        }
    }

    fn int(&self) -> Option<i64> {
        match *self {
            Value::Int(i) => Some(i),
            Value::Bool(b) => Some(b as i64),
            _ => None,
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
enum Tok {
    Num(Value),
    Ident(String),
    Str(String),
    Op(char),
}

fn tokenize(expr: &str) -> Result<Vec<Tok>, String> {
    let cs: Vec<char> = expr.chars().collect();
    let mut i = 0;
    let mut out = Vec::new();
    while i < cs.len() {
        let c = cs[i];
        if c.is_whitespace() {
            i += 1;
        } else if c.is_ascii_digit() || (c == '.' && cs.get(i + 1).is_some_and(|d| d.is_ascii_digit())) {
            let start = i;
            while i < cs.len() && (cs[i].is_ascii_digit() || cs[i] == '.') {
                i += 1;
            }
            if i < cs.len() && (cs[i] == 'e' || cs[i] == 'E') {
                let mut j = i + 1;
                if j < cs.len() && (cs[j] == '+' || cs[j] == '-') {
                    j += 1;
                }
                if j < cs.len() && cs[j].is_ascii_digit() {
                    i = j;
                    while i < cs.len() && cs[i].is_ascii_digit() {
                        i += 1;
                    }
                }
            }
            let t: String = cs[start..i].iter().collect();
            let v = match t.parse::<i64>() {
                Ok(n) => Value::Int(n),
                Err(_) => Value::Float(t.parse::<f64>().map_err(|_| format!("`{t}` is not a number"))?),
            };
            out.push(Tok::Num(v));
        } else if c.is_alphabetic() || c == '_' {
            let start = i;
            while i < cs.len() && (cs[i].is_alphanumeric() || cs[i] == '_') {
                i += 1;
            }
            out.push(Tok::Ident(cs[start..i].iter().collect()));
        } else if c == '\'' || c == '"' {
            let end = cs[i + 1..].iter().position(|&d| d == c).ok_or("an unclosed string")? + i + 1;
            out.push(Tok::Str(cs[i + 1..end].iter().collect()));
            i = end + 1;
        } else if "+-*/()".contains(c) {
            let next = cs.get(i + 1).copied();
            if (c == '*' && next == Some('*')) || (c == '/' && next == Some('/')) {
                return Err(format!("the operator `{c}{c}`"));
            }
            out.push(Tok::Op(c));
            i += 1;
        } else {
            let rest: String = cs[i..].iter().take(8).collect();
            return Err(format!("`{rest}`"));
        }
    }
    Ok(out)
}

impl Expander {
    fn err(file: &Path, m: impl Into<String>) -> InputError {
        InputError::new(file, m)
    }

    fn grow_check(&self, file: &Path) -> InputResult<()> {
        if self.out.len() > MAX_OUTPUT {
            return Err(Self::err(file, format!("xacro: the expanded description exceeds {} MiB", MAX_OUTPUT >> 20)));
        }
        Ok(())
    }

    fn element(&mut self, n: roxmltree::Node, file: &Path, root: bool) -> InputResult<()> {
        let tag = qualified(&n, n.tag_name().name(), n.tag_name().namespace());
        self.out.push('<');
        self.out.push_str(&tag);
        if root {
            for ns in n.namespaces() {
                if XACRO_NAMESPACES.contains(&ns.uri()) || ns.uri() == XML_NAMESPACE {
                    continue;
                }
                match ns.name() {
                    Some(p) => self.out.push_str(&format!(" xmlns:{p}=\"")),
                    None => self.out.push_str(" xmlns=\""),
                }
                escape_into(&mut self.out, ns.uri(), true);
                self.out.push('"');
            }
        }
        for a in n.attributes() {
            if a.namespace().is_some_and(|u| XACRO_NAMESPACES.contains(&u)) {
                return Err(Self::err(
                    file,
                    format!("xacro:{} attribute on <{tag}>: outside the supported xacro subset", a.name()),
                ));
            }
            let v = self.subst(a.value(), file)?;
            self.out.push(' ');
            self.out.push_str(&qualified(&n, a.name(), a.namespace()));
            self.out.push_str("=\"");
            escape_into(&mut self.out, &v, true);
            self.out.push('"');
        }
        if !n.has_children() {
            self.out.push_str("/>");
            return self.grow_check(file);
        }
        self.out.push('>');
        self.children(n, file)?;
        self.out.push_str("</");
        self.out.push_str(&tag);
        self.out.push('>');
        self.grow_check(file)
    }

    fn children(&mut self, n: roxmltree::Node, file: &Path) -> InputResult<()> {
        for c in n.children() {
            if c.is_text() {
                let t = self.subst(c.text().unwrap_or(""), file)?;
                escape_into(&mut self.out, &t, false);
            } else if c.is_element() {
                if is_xacro(&c) {
                    self.directive(c, file)?;
                } else {
                    self.element(c, file, false)?;
                }
            }
        }
        Ok(())
    }

    fn attr<'a>(n: &roxmltree::Node<'a, '_>, name: &str, file: &Path) -> InputResult<&'a str> {
        n.attribute(name)
            .ok_or_else(|| Self::err(file, format!("xacro:{}: needs a {name}=\"…\" attribute", n.tag_name().name())))
    }

    fn directive(&mut self, n: roxmltree::Node, file: &Path) -> InputResult<()> {
        let what = n.tag_name().name();
        match what {
            "arg" => {
                let name = Self::attr(&n, "name", file)?;
                if let Some(d) = n.attribute("default") {
                    let d = self.subst(d, file)?;
                    self.arg_defaults.insert(name.to_string(), d);
                }
                Ok(())
            }
            "property" => {
                let name = Self::attr(&n, "name", file)?;
                if name.is_empty() || !name.chars().all(|c| c.is_alphanumeric() || c == '_') {
                    return Err(Self::err(file, format!("xacro:property: \"{name}\" is not a property name")));
                }
                if n.attribute("lazy_eval") == Some("false") || n.attribute("remove").is_some() {
                    return Err(Self::err(
                        file,
                        format!("xacro:property[{name}]: lazy_eval/remove are outside the supported xacro subset"),
                    ));
                }
                if let Some(s) = n.attribute("scope").filter(|s| *s != "global") {
                    return Err(Self::err(
                        file,
                        format!(
                            "xacro:property[{name}]: scope=\"{s}\" is outside the supported xacro subset (no macros)"
                        ),
                    ));
                }
                let prop = match (n.attribute("value"), n.attribute("default")) {
                    (Some(v), _) => Prop::Text { raw: v.to_string(), file: file.to_path_buf() },
                    (None, Some(d)) => {
                        if self.props.contains_key(name) {
                            return Ok(());
                        }
                        Prop::Text { raw: d.to_string(), file: file.to_path_buf() }
                    }
                    (None, None) => {
                        let src = n.document().input_text();
                        let kids: Vec<_> = n.children().collect();
                        let inner = match (kids.first(), kids.last()) {
                            (Some(a), Some(b)) => &src[a.range().start..b.range().end],
                            _ => "",
                        };
                        let decl: String = XACRO_NAMESPACES
                            .iter()
                            .filter_map(|u| n.lookup_prefix(u).map(|p| format!(" xmlns:{p}=\"{u}\"")))
                            .collect();
                        Prop::Block { xml: format!("<block{decl}>{inner}</block>"), file: file.to_path_buf() }
                    }
                };
                self.props.insert(name.to_string(), prop);
                Ok(())
            }
            "include" => self.include(n, file),
            "if" | "unless" => {
                let raw = Self::attr(&n, "value", file)?;
                let v = self.subst(raw, file)?;
                let truth = match v.trim() {
                    "true" | "True" | "1" => true,
                    "false" | "False" | "0" => false,
                    t => match t.parse::<f64>() {
                        Ok(f) => f != 0.0,
                        Err(_) => {
                            return Err(Self::err(
                                file,
                                format!("xacro:{what}: value \"{raw}\" is \"{t}\", not true or false"),
                            ))
                        }
                    },
                };
                if truth == (what == "if") {
                    self.children(n, file)?;
                }
                Ok(())
            }
            "insert_block" => {
                let name = Self::attr(&n, "name", file)?;
                let (xml, bfile) = match self.props.get(name) {
                    Some(Prop::Block { xml, file }) => (xml.clone(), file.clone()),
                    Some(Prop::Text { .. }) => {
                        return Err(Self::err(
                            file,
                            format!("xacro:insert_block[{name}]: \"{name}\" is a value property, not a block"),
                        ))
                    }
                    None => {
                        return Err(Self::err(
                            file,
                            format!("xacro:insert_block[{name}]: no block property \"{name}\""),
                        ))
                    }
                };
                let doc = roxmltree::Document::parse(&xml).map_err(|e| {
                    Self::err(
                        &bfile,
                        format!("xacro:property[{name}]: the block is not well-formed XML on its own: {e}"),
                    )
                })?;
                self.children(doc.root_element(), &bfile)
            }
            "macro" => Err(Self::err(
                file,
                format!(
                    "xacro:macro[{}]: macros are outside the supported xacro subset ({SUBSET})",
                    n.attribute("name").unwrap_or("?")
                ),
            )),
            "element" | "attribute" | "call" | "eval-comments" | "while" | "arg_if" => {
                Err(Self::err(file, format!("xacro:{what}: outside the supported xacro subset ({SUBSET})")))
            }
            other => Err(Self::err(
                file,
                format!("xacro:{other}: a macro call, and macros are outside the supported xacro subset ({SUBSET})"),
            )),
        }
    }

    fn include(&mut self, n: roxmltree::Node, file: &Path) -> InputResult<()> {
        let raw = Self::attr(&n, "filename", file)?;
        if n.attribute("ns").is_some() {
            return Err(Self::err(file, "xacro:include: ns=\"…\" is outside the supported xacro subset"));
        }
        if self.include_depth >= MAX_INCLUDE_DEPTH {
            return Err(Self::err(
                file,
                format!("xacro:include[{raw}]: includes nest deeper than {MAX_INCLUDE_DEPTH} (an include cycle?)"),
            ));
        }
        let name = self.subst(raw, file)?;
        let dir = file.parent().unwrap_or(Path::new(""));
        let target = match name.strip_prefix("package://") {
            Some(rest) => {
                let (pkg, sub) = rest.split_once('/').unwrap_or((rest, ""));
                let base = Path::new(sub).file_name().map(PathBuf::from).unwrap_or_default();
                let beside = dir.join(&base);
                if base.as_os_str().is_empty() || !beside.is_file() {
                    return Err(Self::err(
                        file,
                        format!(
                            "xacro:include[{raw}]: ROS package \"{pkg}\" cannot be looked up here; put {} next to this file",
                            if base.as_os_str().is_empty() { "the included file".into() } else { base.display().to_string() }
                        ),
                    ));
                }
                beside
            }
            None => {
                let p = Path::new(&name);
                if p.is_absolute() {
                    p.to_path_buf()
                } else {
                    dir.join(p)
                }
            }
        };
        let text = std::fs::read_to_string(&target)
            .map_err(|e| Self::err(file, format!("xacro:include[{raw}]: cannot read {}: {e}", target.display())))?;
        let doc = super::urdf::parse_xml(&target, &text)?;
        self.include_depth += 1;
        let r = self.children(doc.root_element(), &target);
        self.include_depth -= 1;
        r
    }

    /// `$(…)` and `${…}` substitution of attribute or text content.
    fn subst(&mut self, s: &str, file: &Path) -> InputResult<String> {
        if !s.contains('$') {
            return Ok(s.to_string());
        }
        let mut out = String::new();
        let mut i = 0;
        while i < s.len() {
            let rest = &s[i..];
            if rest.starts_with("$${") || rest.starts_with("$$(") {
                out.push_str(&rest[1..3]);
                i += 3;
            } else if let Some(body) = rest.strip_prefix("${") {
                let end = body.find('}').ok_or_else(|| Self::err(file, format!("xacro: unclosed ${{ in \"{s}\"")))?;
                let v = self.eval(&body[..end], file)?;
                out.push_str(&v.text());
                i += 2 + end + 1;
            } else if let Some(body) = rest.strip_prefix("$(") {
                let mut depth = 1;
                let end = body
                    .char_indices()
                    .find(|&(_, c)| {
                        if c == '(' {
                            depth += 1;
                        } else if c == ')' {
                            depth -= 1;
                        }
                        depth == 0
                    })
                    .map(|(k, _)| k)
                    .ok_or_else(|| Self::err(file, format!("xacro: unclosed $( in \"{s}\"")))?;
                out.push_str(&self.extension(&body[..end], file)?);
                i += 2 + end + 1;
            } else {
                let c = rest.chars().next().expect("non-empty");
                out.push(c);
                i += c.len_utf8();
            }
            if out.len() > MAX_VALUE {
                return Err(Self::err(file, format!("xacro: a substituted value exceeds {} MiB", MAX_VALUE >> 20)));
            }
        }
        Ok(out)
    }

    fn extension(&mut self, inner: &str, file: &Path) -> InputResult<String> {
        let words: Vec<&str> = inner.split_whitespace().collect();
        match words.as_slice() {
            ["arg", name] => self.args.get(*name).or_else(|| self.arg_defaults.get(*name)).cloned().ok_or_else(|| {
                Self::err(
                    file,
                    format!("xacro: $(arg {name}): no xacro:arg \"{name}\" with a default, and no value given"),
                )
            }),
            // A package path: `xacro:include` then looks beside the including file.
            ["find", pkg] => Ok(format!("package://{pkg}")),
            [kind, ..] => {
                Err(Self::err(file, format!("xacro: $({kind} …) is outside the supported xacro subset ({SUBSET})")))
            }
            [] => Err(Self::err(file, "xacro: empty $()")),
        }
    }

    fn lookup(&mut self, name: &str, file: &Path, expr: &str) -> InputResult<Value> {
        let (raw, pfile) = match self.props.get(name) {
            Some(Prop::Text { raw, file }) => (raw.clone(), file.clone()),
            Some(Prop::Block { .. }) => {
                return Err(Self::err(
                    file,
                    format!("xacro: ${{{expr}}}: \"{name}\" is a block property (use xacro:insert_block)"),
                ))
            }
            None => {
                return match name {
                    "pi" => Ok(Value::Float(std::f64::consts::PI)),
                    "True" => Ok(Value::Bool(true)),
                    "False" => Ok(Value::Bool(false)),
                    _ => Err(Self::err(file, format!("xacro: ${{{expr}}}: no property named \"{name}\""))),
                }
            }
        };
        if self.eval_stack.iter().any(|n| n == name) || self.eval_stack.len() >= MAX_EVAL_DEPTH {
            return Err(Self::err(
                &pfile,
                format!(
                    "xacro:property[{name}]: its value refers back to itself ({} → {name})",
                    self.eval_stack.join(" → ")
                ),
            ));
        }
        self.eval_stack.push(name.to_string());
        let r = self.subst(&raw, &pfile);
        self.eval_stack.pop();
        Ok(Value::from_text(r?))
    }

    fn eval(&mut self, expr: &str, file: &Path) -> InputResult<Value> {
        let toks = tokenize(expr).map_err(|what| {
            Self::err(file, format!("xacro: ${{{expr}}}: {what} is outside the supported xacro subset ({SUBSET})"))
        })?;
        let mut p = Parser { toks: &toks, at: 0, expr, file };
        let v = p.sum(self)?;
        if p.at != toks.len() {
            return Err(Self::err(file, format!("xacro: ${{{expr}}}: unexpected {:?}", toks[p.at])));
        }
        Ok(v)
    }
}

struct Parser<'t> {
    toks: &'t [Tok],
    at: usize,
    expr: &'t str,
    file: &'t Path,
}

impl Parser<'_> {
    fn err(&self, m: impl std::fmt::Display) -> InputError {
        InputError::new(self.file, format!("xacro: ${{{}}}: {m}", self.expr))
    }

    fn peek(&self) -> Option<&Tok> {
        self.toks.get(self.at)
    }

    fn sum(&mut self, x: &mut Expander) -> InputResult<Value> {
        let mut v = self.product(x)?;
        while let Some(Tok::Op(c @ ('+' | '-'))) = self.peek().cloned() {
            self.at += 1;
            let r = self.product(x)?;
            v = self.binary(c, v, r)?;
        }
        Ok(v)
    }

    fn product(&mut self, x: &mut Expander) -> InputResult<Value> {
        let mut v = self.unary(x)?;
        while let Some(Tok::Op(c @ ('*' | '/'))) = self.peek().cloned() {
            self.at += 1;
            let r = self.unary(x)?;
            v = self.binary(c, v, r)?;
        }
        Ok(v)
    }

    fn unary(&mut self, x: &mut Expander) -> InputResult<Value> {
        match self.peek() {
            Some(Tok::Op('-')) => {
                self.at += 1;
                let v = self.unary(x)?;
                match v {
                    Value::Int(i) => Ok(Value::Int(i.checked_neg().ok_or_else(|| self.err("integer overflow"))?)),
                    Value::Bool(b) => Ok(Value::Int(-(b as i64))),
                    Value::Float(f) => Ok(Value::Float(-f)),
                    Value::Str(s) => Err(self.err(format!("cannot negate the text \"{s}\""))),
                }
            }
            Some(Tok::Op('+')) => {
                self.at += 1;
                self.unary(x)
            }
            _ => self.atom(x),
        }
    }

    fn atom(&mut self, x: &mut Expander) -> InputResult<Value> {
        let t = self.peek().cloned().ok_or_else(|| self.err("the expression ends too early"))?;
        self.at += 1;
        match t {
            Tok::Num(v) => Ok(v),
            Tok::Str(s) => Ok(Value::Str(s)),
            Tok::Ident(name) => {
                if self.peek() == Some(&Tok::Op('(')) {
                    return Err(self
                        .err(format!("the function call {name}(…) is outside the supported xacro subset ({SUBSET})")));
                }
                x.lookup(&name, self.file, self.expr)
            }
            Tok::Op('(') => {
                let v = self.sum(x)?;
                if self.peek() != Some(&Tok::Op(')')) {
                    return Err(self.err("missing )"));
                }
                self.at += 1;
                Ok(v)
            }
            Tok::Op(c) => Err(self.err(format!("unexpected `{c}`"))),
        }
    }

    fn binary(&self, op: char, a: Value, b: Value) -> InputResult<Value> {
        if let (Value::Str(x), Value::Str(y)) = (&a, &b) {
            if op == '+' {
                return Ok(Value::Str(format!("{x}{y}")));
            }
        }
        let (Some(fa), Some(fb)) = (a.number(), b.number()) else {
            let show = |v: &Value| match v {
                Value::Str(s) => format!("the text \"{s}\""),
                v => v.text(),
            };
            return Err(self.err(format!("cannot apply `{op}` to {} and {}", show(&a), show(&b))));
        };
        if op == '/' {
            if fb == 0.0 {
                return Err(self.err("division by zero"));
            }
            return Ok(Value::Float(fa / fb));
        }
        if let (Some(ia), Some(ib)) = (a.int(), b.int()) {
            let r = match op {
                '+' => ia.checked_add(ib),
                '-' => ia.checked_sub(ib),
                _ => ia.checked_mul(ib),
            };
            return r.map(Value::Int).ok_or_else(|| self.err("integer overflow"));
        }
        Ok(Value::Float(match op {
            '+' => fa + fb,
            '-' => fa - fb,
            _ => fa * fb,
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn x(body: &str) -> InputResult<String> {
        let text = format!("<robot name=\"r\" xmlns:xacro=\"http://ros.org/wiki/xacro\">{body}</robot>");
        expand(Path::new("r.urdf.xacro"), &text, &[])
    }

    #[test]
    fn python_numbers() {
        assert_eq!(py_float(1.0), "1.0");
        assert_eq!(py_float(108.0 / 255.0), "0.4235294117647059");
        assert_eq!(py_float(-0.5), "-0.5");
        assert_eq!(
            x("<a v=\"${3*2} ${3/2} ${-(1+2)*0.5} ${2*pi}\"/>").unwrap(),
            format!("<robot name=\"r\"><a v=\"6 1.5 -1.5 {}\"/></robot>", 2.0 * std::f64::consts::PI)
        );
    }

    #[test]
    fn escapes_and_text() {
        let out = x("<xacro:property name=\"w\" value=\"0.5\"/><t>$${w} ${w} &amp;</t>").unwrap();
        assert_eq!(out, "<robot name=\"r\"><t>${w} 0.5 &amp;</t></robot>");
    }
}
