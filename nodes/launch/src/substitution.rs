//! Substitutions of the launch frontends (`$(name arg …)`, nested, quoted), parsed by the grammar of
//! `launch/frontend/grammar.lark` and evaluated against a [`Scope`] of launch configurations.

use std::path::PathBuf;

use anyhow::Context as _;

/// A parsed text: literal pieces and substitutions.
#[derive(Debug, Clone, PartialEq)]
pub enum Part {
    Text(String),
    Substitution { name: String, args: Vec<Vec<Part>> },
}

/// What substitutions read: launch configurations, the environment, packages, the current file.
pub trait Scope {
    fn configuration(&self, name: &str) -> Option<String>;
    fn env(&self, name: &str) -> Option<String>;
    /// The prefix of an ament package (the directory holding `share/<pkg>`).
    fn package_prefix(&self, package: &str) -> anyhow::Result<PathBuf>;
    /// The directory and the file of the launch file being read.
    fn current_file(&self) -> PathBuf;
    /// The same anonymous name for the same `name` throughout one launch.
    fn anon(&mut self, name: &str) -> String;
    /// `set_env` (Some) / `unset_env` (None) so far, for commands `$(command)` runs.
    fn env_overrides(&self) -> Vec<(String, Option<String>)> {
        Vec::new()
    }
}

/// The most `$(` one value may hold: it bounds how deep substitutions nest, which the parser's recursion
/// follows (10⁴ nested ones could overflow the stack; the fuzz target `launch_yaml` died of a stack
/// overflow, so every recursion of the launch readers is bounded now).
pub const MAX_SUBSTITUTIONS: usize = 256;

/// Parses `$(…)` substitutions in `text`. Outside substitutions `\$` and `\\` are escapes; inside, a
/// space separates arguments and `'…'` / `"…"` group them (substitutions nest inside quotes too).
pub fn parse(text: &str) -> anyhow::Result<Vec<Part>> {
    let count = text.matches("$(").count();
    anyhow::ensure!(
        count <= MAX_SUBSTITUTIONS,
        "a value holds {count} substitutions: at most {MAX_SUBSTITUTIONS} may be in one"
    );
    let chars: Vec<char> = text.chars().collect();
    let mut at = 0;
    let parts = template(&chars, &mut at, text)?;
    debug_assert_eq!(at, chars.len());
    Ok(parts)
}

fn template(chars: &[char], at: &mut usize, text: &str) -> anyhow::Result<Vec<Part>> {
    let mut parts = Vec::new();
    let mut literal = String::new();
    while *at < chars.len() {
        match chars[*at] {
            '\\' if matches!(chars.get(*at + 1), Some('$' | '\\')) => {
                literal.push(chars[*at + 1]);
                *at += 2;
            }
            '$' if chars.get(*at + 1) == Some(&'(') => {
                if !literal.is_empty() {
                    parts.push(Part::Text(std::mem::take(&mut literal)));
                }
                parts.push(substitution(chars, at, text)?);
            }
            c => {
                literal.push(c);
                *at += 1;
            }
        }
    }
    if !literal.is_empty() {
        parts.push(Part::Text(literal));
    }
    Ok(parts)
}

fn substitution(chars: &[char], at: &mut usize, text: &str) -> anyhow::Result<Part> {
    let start = *at;
    *at += 2;
    let name_start = *at;
    while *at < chars.len() && (chars[*at].is_alphanumeric() || matches!(chars[*at], '-' | '_')) {
        *at += 1;
    }
    let name: String = chars[name_start..*at].iter().collect();
    anyhow::ensure!(
        !name.is_empty(),
        "substitution at character {} of '{text}' has no name",
        start + 1
    );
    let mut args = Vec::new();
    loop {
        while *at < chars.len() && chars[*at].is_whitespace() {
            *at += 1;
        }
        match chars.get(*at) {
            None => anyhow::bail!("unclosed substitution $({name} … in '{text}'"),
            Some(')') => {
                *at += 1;
                return Ok(Part::Substitution { name, args });
            }
            Some(_) => args.push(argument(chars, at, text)?),
        }
    }
}

/// One argument: unquoted text, quoted strings and substitutions up to the next space or `)`.
fn argument(chars: &[char], at: &mut usize, text: &str) -> anyhow::Result<Vec<Part>> {
    let mut parts = Vec::new();
    let mut literal = String::new();
    let flush = |literal: &mut String, parts: &mut Vec<Part>| {
        if !literal.is_empty() {
            parts.push(Part::Text(std::mem::take(literal)));
        }
    };
    while let Some(&c) = chars.get(*at) {
        match c {
            c if c.is_whitespace() => break,
            ')' => break,
            '\\' if matches!(chars.get(*at + 1), Some('\\' | '$' | '\'' | '"' | ')')) => {
                literal.push(chars[*at + 1]);
                *at += 2;
            }
            '$' if chars.get(*at + 1) == Some(&'(') => {
                flush(&mut literal, &mut parts);
                parts.push(substitution(chars, at, text)?);
            }
            '\'' | '"' => {
                let quote = c;
                *at += 1;
                loop {
                    match chars.get(*at) {
                        None => anyhow::bail!("unterminated {quote} quote in '{text}'"),
                        Some(&q) if q == quote => {
                            *at += 1;
                            break;
                        }
                        Some('\\') if chars.get(*at + 1).is_some_and(|n| *n == quote || *n == '\\') => {
                            literal.push(chars[*at + 1]);
                            *at += 2;
                        }
                        Some('$') if chars.get(*at + 1) == Some(&'(') => {
                            flush(&mut literal, &mut parts);
                            parts.push(substitution(chars, at, text)?);
                        }
                        Some(&other) => {
                            literal.push(other);
                            *at += 1;
                        }
                    }
                }
                // An empty quoted argument is still an argument.
                if parts.is_empty() && literal.is_empty() {
                    parts.push(Part::Text(String::new()));
                }
            }
            other => {
                literal.push(other);
                *at += 1;
            }
        }
    }
    flush(&mut literal, &mut parts);
    Ok(parts)
}

/// Parses and evaluates `text`.
pub fn substitute(text: &str, scope: &mut dyn Scope) -> anyhow::Result<String> {
    evaluate(&parse(text)?, scope)
}

/// Evaluates parsed parts.
pub fn evaluate(parts: &[Part], scope: &mut dyn Scope) -> anyhow::Result<String> {
    let mut out = String::new();
    for part in parts {
        match part {
            Part::Text(t) => out.push_str(t),
            Part::Substitution { name, args } => {
                let args = args
                    .iter()
                    .map(|a| evaluate(a, scope))
                    .collect::<anyhow::Result<Vec<_>>>()?;
                out.push_str(&apply(name, &args, scope)?);
            }
        }
    }
    Ok(out)
}

/// `true`/`false`/`1`/`0` in any case, as launch's conditions and boolean substitutions accept.
pub fn parse_bool(value: &str, what: &str) -> anyhow::Result<bool> {
    match value.to_ascii_lowercase().as_str() {
        "true" | "1" => Ok(true),
        "false" | "0" => Ok(false),
        _ => anyhow::bail!("{what}: expected true, false, 1 or 0, got '{value}'"),
    }
}

fn text_bool(b: bool) -> String {
    if b { "true" } else { "false" }.to_owned()
}

fn apply(name: &str, args: &[String], scope: &mut dyn Scope) -> anyhow::Result<String> {
    let arity = |min: usize, max: usize| -> anyhow::Result<()> {
        anyhow::ensure!(
            (min..=max).contains(&args.len()),
            "$({name}) takes {} argument{}, got {}: {args:?}",
            if min == max {
                min.to_string()
            } else {
                format!("{min} to {max}")
            },
            if max == 1 { "" } else { "s" },
            args.len()
        );
        Ok(())
    };
    Ok(match name {
        "var" => {
            arity(1, 2)?;
            match (scope.configuration(&args[0]), args.get(1)) {
                (Some(v), _) => v,
                (None, Some(default)) => default.clone(),
                (None, None) => anyhow::bail!(
                    "$(var {}): no argument or let named '{}' is set here",
                    args[0],
                    args[0]
                ),
            }
        }
        "env" => {
            arity(1, 2)?;
            match (scope.env(&args[0]), args.get(1)) {
                (Some(v), _) => v,
                (None, Some(default)) => default.clone(),
                (None, None) => anyhow::bail!(
                    "$(env {}): the environment variable is not set (give a default: $(env {} VALUE))",
                    args[0],
                    args[0]
                ),
            }
        }
        "dirname" => {
            arity(0, 0)?;
            let file = scope.current_file();
            file.parent().unwrap_or(&file).display().to_string()
        }
        "filename" => {
            arity(0, 0)?;
            scope.current_file().display().to_string()
        }
        "anon" => {
            arity(1, 1)?;
            scope.anon(&args[0])
        }
        "eval" => {
            arity(1, usize::MAX)?;
            let expression = args.join(" ");
            crate::python_expr::evaluate(&expression)
                .map_err(|e| anyhow::anyhow!("$(eval {expression}): {e}"))?
        }
        "not" => {
            arity(1, 1)?;
            text_bool(!parse_bool(&args[0], "$(not)")?)
        }
        "and" | "or" => {
            arity(2, 2)?;
            let (a, b) = (
                parse_bool(&args[0], &format!("$({name})"))?,
                parse_bool(&args[1], &format!("$({name})"))?,
            );
            text_bool(if name == "and" { a && b } else { a || b })
        }
        "equals" | "not-equals" => {
            arity(2, 2)?;
            let same = loosely_equal(&args[0], &args[1]);
            text_bool(same == (name == "equals"))
        }
        "if" => {
            // IfElseSubstitution: the condition as IfCondition reads it, the else part optional.
            arity(2, 3)?;
            if parse_bool(args[0].trim(), "$(if)")? {
                args[1].clone()
            } else {
                args.get(2).cloned().unwrap_or_default()
            }
        }
        "file-content" => {
            arity(1, 1)?;
            std::fs::read_to_string(&args[0])
                .map_err(|e| anyhow::anyhow!("$(file-content {}): {e}", args[0]))?
        }
        "command" => {
            arity(1, 2)?;
            run_command(&args[0], args.get(1).map_or("fail", String::as_str), scope)?
        }
        "find-pkg-prefix" => {
            arity(1, 1)?;
            scope.package_prefix(&args[0])?.display().to_string()
        }
        "find-pkg-share" => {
            arity(1, 1)?;
            scope
                .package_prefix(&args[0])?
                .join("share")
                .join(&args[0])
                .display()
                .to_string()
        }
        "find-exec" => {
            arity(1, 1)?;
            let path = scope.env("PATH").unwrap_or_default();
            std::env::split_paths(&path)
                .map(|dir| dir.join(&args[0]))
                .find(|p| crate::ament::is_executable(p))
                .with_context(|| format!("$(find-exec {}): not found on PATH", args[0]))?
                .display()
                .to_string()
        }
        "exec-in-pkg" | "exec_in_pkg" => {
            arity(2, 2)?;
            let prefix = scope.package_prefix(&args[1])?;
            let exec = prefix.join("lib").join(&args[1]).join(&args[0]);
            anyhow::ensure!(
                crate::ament::is_executable(&exec),
                "$({name} {} {}): no executable {}",
                args[0],
                args[1],
                exec.display()
            );
            exec.display().to_string()
        }
        other => anyhow::bail!(
            "unknown substitution $({other}) (known: var, env, dirname, filename, anon, eval, if, not, \
             and, or, equals, not-equals, find-pkg-share, find-pkg-prefix, find-exec, exec-in-pkg, \
             file-content, command)"
        ),
    })
}

/// `Command`: the line split as a POSIX shell would (no shell runs), its standard output; a failed
/// command, or output on stderr with `on_stderr` `fail` (the default), is an error; `capture` appends
/// stderr, `warn` and `ignore` drop it.
fn run_command(line: &str, on_stderr: &str, scope: &dyn Scope) -> anyhow::Result<String> {
    anyhow::ensure!(
        ["fail", "warn", "ignore", "capture"].contains(&on_stderr),
        "$(command {line} {on_stderr}): on_stderr must be fail, warn, ignore or capture"
    );
    let words = crate::resolve::split_command(line)?;
    let (program, args) = words
        .split_first()
        .ok_or_else(|| anyhow::anyhow!("$(command): the command is empty"))?;
    let mut command = std::process::Command::new(program);
    command.args(args).stdin(std::process::Stdio::null());
    for (k, v) in scope.env_overrides() {
        match v {
            Some(v) => command.env(k, v),
            None => command.env_remove(k),
        };
    }
    let out = command
        .output()
        .map_err(|e| anyhow::anyhow!("$(command {line}): cannot run {program}: {e}"))?;
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    anyhow::ensure!(
        out.status.success(),
        "$(command {line}): {program} failed ({}){}",
        out.status,
        if stderr.is_empty() {
            String::new()
        } else {
            format!(": {}", stderr.trim_end())
        }
    );
    let mut text = String::from_utf8_lossy(&out.stdout).into_owned();
    if !stderr.is_empty() {
        match on_stderr {
            "fail" => anyhow::bail!(
                "$(command {line}): {program} wrote to stderr: {}",
                stderr.trim_end()
            ),
            "warn" => tracing::warn!("$(command {line}): {}", stderr.trim_end()),
            "capture" => text.push_str(&stderr),
            _ => {}
        }
    }
    Ok(text)
}

/// `EqualsSubstitution`: booleans and numbers compare by value (`True` = `true`, `1.0` = `1`), other
/// text as text.
fn loosely_equal(a: &str, b: &str) -> bool {
    let as_bool = |s: &str| match s.to_ascii_lowercase().as_str() {
        "true" => Some(true),
        "false" => Some(false),
        _ => None,
    };
    if let (Some(x), Some(y)) = (as_bool(a), as_bool(b)) {
        return x == y;
    }
    if let (Ok(x), Ok(y)) = (a.parse::<f64>(), b.parse::<f64>()) {
        return x == y;
    }
    a == b
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    struct Fixed(HashMap<String, String>, usize);

    impl Scope for Fixed {
        fn configuration(&self, name: &str) -> Option<String> {
            self.0.get(name).cloned()
        }
        fn env(&self, name: &str) -> Option<String> {
            (name == "HOME_TEST").then(|| "/home/robot".to_owned())
        }
        fn package_prefix(&self, package: &str) -> anyhow::Result<PathBuf> {
            anyhow::ensure!(package == "demo_pkg", "package '{package}' not found");
            Ok(PathBuf::from("/opt/ws/install/demo_pkg"))
        }
        fn current_file(&self) -> PathBuf {
            PathBuf::from("/ws/launch/top.launch.yaml")
        }
        fn anon(&mut self, name: &str) -> String {
            self.1 += 1;
            format!("{name}_{}", self.1)
        }
    }

    fn scope() -> Fixed {
        Fixed(
            HashMap::from([
                ("use_sim".into(), "True".into()),
                ("robot".into(), "r2".into()),
                ("rate".into(), "15".into()),
            ]),
            0,
        )
    }

    #[test]
    fn nested_quoted_and_escaped() {
        let mut s = scope();
        for (text, expected) in [
            ("plain text", "plain text"),
            ("$(var robot)/base", "r2/base"),
            (
                "$(find-pkg-share demo_pkg)/config/$(var robot).yaml",
                "/opt/ws/install/demo_pkg/share/demo_pkg/config/r2.yaml",
            ),
            ("$(find-pkg-prefix demo_pkg)", "/opt/ws/install/demo_pkg"),
            ("$(var missing 'fallback value')", "fallback value"),
            ("$(env HOME_TEST)", "/home/robot"),
            ("$(env NOT_SET_ANYWHERE '')", ""),
            ("$(not $(var use_sim))", "false"),
            ("$(and $(var use_sim) $(not false))", "true"),
            ("$(or false 0)", "false"),
            ("$(equals $(var rate) 15.0)", "true"),
            ("$(not-equals $(var robot) r2)", "false"),
            ("$(eval $(var rate) * 2)", "30"),
            ("$(eval '\"$(var robot)\" == \"r2\"')", "True"),
            ("$(eval \"'$(var use_sim)'.lower() == 'true'\")", "True"),
            ("$(dirname)", "/ws/launch"),
            ("$(filename)", "/ws/launch/top.launch.yaml"),
            ("cost \\$(var robot)", "cost $(var robot)"),
            ("$(anon talker) $(anon listener)", "talker_1 listener_2"),
            ("$(if $(var use_sim) sim real)", "sim"),
            ("$(if $(not $(var use_sim)) 'gdb -ex run --args')", ""),
            ("$(command 'echo a  b')", "a b\n"),
            (
                "$(command 'sh -c \"echo out; echo err >&2\"' capture)",
                "out\nerr\n",
            ),
        ] {
            assert_eq!(substitute(text, &mut s).unwrap(), expected, "{text}");
        }
    }

    #[test]
    fn errors_name_the_substitution() {
        let mut s = scope();
        for (text, message) in [
            ("$(var nope)", "$(var nope): no argument or let named 'nope'"),
            ("$(env NOT_SET_ANYWHERE)", "the environment variable is not set"),
            ("$(find-pkg-share other_pkg)", "package 'other_pkg' not found"),
            ("$(not maybe)", "expected true, false, 1 or 0, got 'maybe'"),
            ("$(var robot", "unclosed substitution"),
            ("$(bogus x)", "unknown substitution $(bogus)"),
            ("$(and true)", "$(and) takes 2 arguments, got 1"),
            ("$(eval 1 +)", "$(eval 1 +)"),
            ("$(var 'open)", "unterminated ' quote"),
            ("$(command 'sh -c \"echo err >&2\"')", "wrote to stderr: err"),
            ("$(command false)", "false failed"),
            (
                "$(file-content /nonexistent/file)",
                "$(file-content /nonexistent/file)",
            ),
            ("$(if maybe a b)", "$(if): expected true, false, 1 or 0"),
        ] {
            let err = substitute(text, &mut s).unwrap_err().to_string();
            assert!(err.contains(message), "{text}: {err}");
        }
    }

    #[test]
    fn deeply_nested_substitutions_are_an_error_not_a_stack_overflow() {
        let nested = |n: usize| format!("{}x{}", "$(var ".repeat(n), ")".repeat(n));
        assert!(parse(&nested(256)).is_ok());
        let e = parse(&nested(10_000)).unwrap_err().to_string();
        assert_eq!(e, "a value holds 10000 substitutions: at most 256 may be in one");
    }

    #[test]
    fn arguments_split_on_spaces_outside_quotes() {
        let parts = parse("$(eval 'a b' c$(var x)d)").unwrap();
        let Part::Substitution { name, args } = &parts[0] else {
            panic!("{parts:?}")
        };
        assert_eq!(name, "eval");
        assert_eq!(args.len(), 2);
        assert_eq!(args[0], [Part::Text("a b".into())]);
        assert_eq!(args[1].len(), 3);
    }
}
