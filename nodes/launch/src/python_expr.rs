//! `$(eval EXPR)`: the subset of Python expressions launch files use (literals, arithmetic, comparisons,
//! `and`/`or`/`not`, `x if c else y`, `in`, `math` and a few builtins), evaluated and printed as `str()`.

use std::fmt;

/// A Python value of the subset.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    None,
    Bool(bool),
    Int(i64),
    Float(f64),
    Str(String),
    List(Vec<Value>),
}

/// Why an expression cannot be evaluated (the message reads like Python's).
#[derive(Debug, thiserror::Error, PartialEq)]
#[error("{0}")]
pub struct ExprError(pub String);

/// How deep the recursive rules may nest: a parenthesis is three levels (its conditional, `not` and
/// unary rules), so 100 parentheses (Python's parser stops at 200), each level a few stack frames.
pub const MAX_NESTING: usize = 300;

/// The longest string a repetition (`'a' * n`) may make: 16 MiB.
pub const MAX_REPEAT_BYTES: u64 = 16 << 20;

/// `s` as Python's repr would quote it, shortened for messages.
fn quoted(s: &str) -> String {
    let short: String = s.chars().take(20).collect();
    format!("'{short}{}'", if short.len() < s.len() { "…" } else { "" })
}

fn err<T>(message: impl Into<String>) -> Result<T, ExprError> {
    Err(ExprError(message.into()))
}

/// Evaluates `source` and returns `str()` of the result, as `PythonExpression` prints it.
pub fn evaluate(source: &str) -> Result<String, ExprError> {
    let tokens = tokenize(source)?;
    let mut parser = Parser {
        tokens,
        at: 0,
        depth: 0,
    };
    let value = parser.ternary()?;
    if parser.at != parser.tokens.len() {
        return err(format!("unexpected '{}' in '{source}'", parser.tokens[parser.at]));
    }
    Ok(value.to_string())
}

#[derive(Debug, Clone, PartialEq)]
enum Token {
    Int(i64),
    Float(f64),
    Str(String),
    Name(String),
    Op(&'static str),
}

impl fmt::Display for Token {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Token::Int(i) => write!(f, "{i}"),
            Token::Float(x) => write!(f, "{x}"),
            Token::Str(s) => write!(f, "{s:?}"),
            Token::Name(n) => f.write_str(n),
            Token::Op(o) => f.write_str(o),
        }
    }
}

const OPERATORS: [&str; 24] = [
    "**", "//", "==", "!=", "<=", ">=", "+", "-", "*", "/", "%", "<", ">", "(", ")", "[", "]", ",", ".", "~",
    "&", "|", "^", ":",
];

fn tokenize(source: &str) -> Result<Vec<Token>, ExprError> {
    let chars: Vec<char> = source.chars().collect();
    let mut tokens = Vec::new();
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        if c.is_whitespace() {
            i += 1;
        } else if c.is_ascii_digit() || (c == '.' && chars.get(i + 1).is_some_and(char::is_ascii_digit)) {
            let start = i;
            while i < chars.len()
                && (chars[i].is_ascii_alphanumeric()
                    || chars[i] == '.'
                    || chars[i] == '_'
                    || ((chars[i] == '+' || chars[i] == '-') && matches!(chars[i - 1], 'e' | 'E')))
            {
                i += 1;
            }
            let text: String = chars[start..i].iter().filter(|&&c| c != '_').collect();
            let token = if text.contains(['.', 'e', 'E']) && !text.starts_with("0x") {
                text.parse().map(Token::Float).ok()
            } else if let Some(hex) = text.strip_prefix("0x") {
                i64::from_str_radix(hex, 16).map(Token::Int).ok()
            } else {
                text.parse().map(Token::Int).ok()
            };
            tokens.push(token.ok_or_else(|| ExprError(format!("invalid number '{text}'")))?);
        } else if c == '\'' || c == '"' {
            let mut text = String::new();
            i += 1;
            loop {
                match chars.get(i) {
                    None => return err(format!("unterminated string in '{source}'")),
                    Some(&q) if q == c => break,
                    Some('\\') => {
                        i += 1;
                        match chars.get(i) {
                            Some('n') => text.push('\n'),
                            Some('t') => text.push('\t'),
                            Some(&other) => text.push(other),
                            None => return err(format!("unterminated string in '{source}'")),
                        }
                    }
                    Some(&other) => text.push(other),
                }
                i += 1;
            }
            i += 1;
            tokens.push(Token::Str(text));
        } else if c.is_alphabetic() || c == '_' {
            let start = i;
            while i < chars.len() && (chars[i].is_alphanumeric() || chars[i] == '_') {
                i += 1;
            }
            tokens.push(Token::Name(chars[start..i].iter().collect()));
        } else {
            let rest: String = chars[i..chars.len().min(i + 2)].iter().collect();
            let op = OPERATORS
                .iter()
                .find(|op| rest.starts_with(*op))
                .ok_or_else(|| ExprError(format!("unexpected character '{c}' in '{source}'")))?;
            i += op.chars().count();
            tokens.push(Token::Op(op));
        }
    }
    Ok(tokens)
}

struct Parser {
    tokens: Vec<Token>,
    at: usize,
    /// Nesting of the recursive rules now (parentheses, unary operators, conditionals).
    depth: usize,
}

impl Parser {
    fn peek(&self) -> Option<&Token> {
        self.tokens.get(self.at)
    }

    fn eat_op(&mut self, op: &str) -> bool {
        if matches!(self.peek(), Some(Token::Op(o)) if *o == op) {
            self.at += 1;
            true
        } else {
            false
        }
    }

    fn eat_name(&mut self, name: &str) -> bool {
        if matches!(self.peek(), Some(Token::Name(n)) if n == name) {
            self.at += 1;
            true
        } else {
            false
        }
    }

    fn expect_op(&mut self, op: &str) -> Result<(), ExprError> {
        if self.eat_op(op) {
            Ok(())
        } else {
            err(format!(
                "expected '{op}', found {}",
                self.peek().map_or("the end".to_string(), |t| format!("'{t}'"))
            ))
        }
    }

    // Python's precedence, lowest first: ternary, or, and, not, comparisons, |, ^, &, + -, * / // %,
    // unary, **, calls and attributes.
    /// Runs a recursive rule one level deeper, or fails past [`MAX_NESTING`]: 10⁴ parentheses (or
    /// minus signs) could overflow the stack and kill the launcher (the fuzz target `launch_yaml` died
    /// of a stack overflow).
    fn nested(&mut self, rule: fn(&mut Self) -> Result<Value, ExprError>) -> Result<Value, ExprError> {
        if self.depth >= MAX_NESTING {
            return err(format!("expression nested more than {MAX_NESTING} levels deep"));
        }
        self.depth += 1;
        let value = rule(self);
        self.depth -= 1;
        value
    }

    fn ternary(&mut self) -> Result<Value, ExprError> {
        self.nested(Self::ternary_rule)
    }

    fn ternary_rule(&mut self) -> Result<Value, ExprError> {
        let value = self.or()?;
        if self.eat_name("if") {
            let condition = self.or()?;
            if !self.eat_name("else") {
                return err("expected 'else' in a conditional expression");
            }
            let other = self.ternary()?;
            return Ok(if condition.truthy() { value } else { other });
        }
        Ok(value)
    }

    fn or(&mut self) -> Result<Value, ExprError> {
        let mut value = self.and()?;
        while self.eat_name("or") {
            let right = self.and()?;
            if !value.truthy() {
                value = right;
            }
        }
        Ok(value)
    }

    fn and(&mut self) -> Result<Value, ExprError> {
        let mut value = self.not()?;
        while self.eat_name("and") {
            let right = self.not()?;
            if value.truthy() {
                value = right;
            }
        }
        Ok(value)
    }

    fn not(&mut self) -> Result<Value, ExprError> {
        self.nested(Self::not_rule)
    }

    fn not_rule(&mut self) -> Result<Value, ExprError> {
        if self.eat_name("not") {
            return Ok(Value::Bool(!self.not()?.truthy()));
        }
        self.comparison()
    }

    fn comparison(&mut self) -> Result<Value, ExprError> {
        let mut left = self.bit_or()?;
        let mut result = true;
        let mut compared = false;
        loop {
            let op = match self.peek() {
                Some(Token::Op(o)) if ["==", "!=", "<", "<=", ">", ">="].contains(o) => *o,
                Some(Token::Name(n)) if n == "in" => "in",
                Some(Token::Name(n)) if n == "is" => "is",
                Some(Token::Name(n))
                    if n == "not"
                        && matches!(self.tokens.get(self.at + 1), Some(Token::Name(m)) if m == "in") =>
                {
                    self.at += 1;
                    "not in"
                }
                _ => break,
            };
            self.at += 1;
            let op = if op == "is" && self.eat_name("not") {
                "is not"
            } else {
                op
            };
            let right = self.bit_or()?;
            result &= compare(&left, op, &right)?;
            compared = true;
            left = right;
        }
        Ok(if compared { Value::Bool(result) } else { left })
    }

    fn bit_or(&mut self) -> Result<Value, ExprError> {
        let mut value = self.bit_xor()?;
        while self.eat_op("|") {
            value = int_op(&value, &self.bit_xor()?, "|", |a, b| a | b)?;
        }
        Ok(value)
    }

    fn bit_xor(&mut self) -> Result<Value, ExprError> {
        let mut value = self.bit_and()?;
        while self.eat_op("^") {
            value = int_op(&value, &self.bit_and()?, "^", |a, b| a ^ b)?;
        }
        Ok(value)
    }

    fn bit_and(&mut self) -> Result<Value, ExprError> {
        let mut value = self.sum()?;
        while self.eat_op("&") {
            value = int_op(&value, &self.sum()?, "&", |a, b| a & b)?;
        }
        Ok(value)
    }

    fn sum(&mut self) -> Result<Value, ExprError> {
        let mut value = self.product()?;
        loop {
            if self.eat_op("+") {
                value = arithmetic(&value, "+", &self.product()?)?;
            } else if self.eat_op("-") {
                value = arithmetic(&value, "-", &self.product()?)?;
            } else {
                return Ok(value);
            }
        }
    }

    fn product(&mut self) -> Result<Value, ExprError> {
        let mut value = self.unary()?;
        loop {
            let op = match self.peek() {
                Some(Token::Op(o)) if ["*", "/", "//", "%"].contains(o) => *o,
                _ => return Ok(value),
            };
            self.at += 1;
            value = arithmetic(&value, op, &self.unary()?)?;
        }
    }

    fn unary(&mut self) -> Result<Value, ExprError> {
        self.nested(Self::unary_rule)
    }

    fn unary_rule(&mut self) -> Result<Value, ExprError> {
        if self.eat_op("-") {
            return match self.unary()? {
                Value::Int(i) => Ok(Value::Int(-i)),
                Value::Float(x) => Ok(Value::Float(-x)),
                Value::Bool(b) => Ok(Value::Int(-i64::from(b))),
                other => err(format!("bad operand type for unary -: '{}'", other.type_name())),
            };
        }
        if self.eat_op("+") {
            return self.unary();
        }
        if self.eat_op("~") {
            return match self.unary()? {
                Value::Int(i) => Ok(Value::Int(!i)),
                other => err(format!("bad operand type for unary ~: '{}'", other.type_name())),
            };
        }
        self.power()
    }

    fn power(&mut self) -> Result<Value, ExprError> {
        let base = self.postfix()?;
        if self.eat_op("**") {
            let exponent = self.unary()?;
            return arithmetic(&base, "**", &exponent);
        }
        Ok(base)
    }

    /// A primary (literal, name, call, parenthesised or list) followed by `.method(…)` and `[index]`.
    fn postfix(&mut self) -> Result<Value, ExprError> {
        let mut value = match self.peek().cloned() {
            Some(Token::Name(n)) => {
                self.at += 1;
                let mut path = n;
                if path == "math" {
                    self.expect_op(".")?;
                    match self.peek().cloned() {
                        Some(Token::Name(attr)) => {
                            self.at += 1;
                            path = format!("math.{attr}");
                        }
                        _ => return err("expected a name after 'math.'"),
                    }
                }
                if self.eat_op("(") {
                    let args = self.arguments()?;
                    call(&path, &args)?
                } else {
                    name_value(&path)?
                }
            }
            _ => self.atom()?,
        };
        loop {
            if self.eat_op("[") {
                let index = self.ternary()?;
                self.expect_op("]")?;
                value = subscript(&value, &index)?;
            } else if self.eat_op(".") {
                let Some(Token::Name(method)) = self.peek().cloned() else {
                    return err("expected a method name after '.'");
                };
                self.at += 1;
                self.expect_op("(")?;
                let args = self.arguments()?;
                value = method_call(&value, &method, &args)?;
            } else {
                return Ok(value);
            }
        }
    }

    /// Call arguments after `(`, through the closing `)`.
    fn arguments(&mut self) -> Result<Vec<Value>, ExprError> {
        let mut args = Vec::new();
        if !self.eat_op(")") {
            loop {
                args.push(self.ternary()?);
                if self.eat_op(")") {
                    break;
                }
                self.expect_op(",")?;
            }
        }
        Ok(args)
    }

    fn atom(&mut self) -> Result<Value, ExprError> {
        let token = self.peek().cloned();
        self.at += 1;
        Ok(match token {
            Some(Token::Int(i)) => Value::Int(i),
            Some(Token::Float(x)) => Value::Float(x),
            Some(Token::Str(mut s)) => {
                // Adjacent literals concatenate, as in Python.
                while let Some(Token::Str(more)) = self.peek() {
                    s.push_str(more);
                    self.at += 1;
                }
                Value::Str(s)
            }
            Some(Token::Op("(")) => {
                let v = self.ternary()?;
                self.expect_op(")")?;
                v
            }
            Some(Token::Op("[")) => {
                let mut items = Vec::new();
                if !self.eat_op("]") {
                    loop {
                        items.push(self.ternary()?);
                        if self.eat_op("]") || (self.eat_op(",") && self.eat_op("]")) {
                            break;
                        }
                    }
                }
                Value::List(items)
            }
            Some(other) => return err(format!("unexpected '{other}'")),
            None => return err("unexpected end of expression"),
        })
    }
}

/// The string methods launch files call (`'$(var x)'.lower() == 'true'`).
fn method_call(value: &Value, method: &str, args: &[Value]) -> Result<Value, ExprError> {
    let Value::Str(s) = value else {
        return err(format!(
            "'{}' object has no attribute '{method}' here",
            value.type_name()
        ));
    };
    let text = |i: usize| match args.get(i) {
        Some(Value::Str(a)) => Ok(a.as_str()),
        _ => err(format!("{method}() needs a string as argument {}", i + 1)),
    };
    Ok(match method {
        "lower" => Value::Str(s.to_lowercase()),
        "upper" => Value::Str(s.to_uppercase()),
        "strip" => Value::Str(s.trim().to_owned()),
        "startswith" => Value::Bool(s.starts_with(text(0)?)),
        "endswith" => Value::Bool(s.ends_with(text(0)?)),
        "replace" => Value::Str(s.replace(text(0)?, text(1)?)),
        "split" if args.is_empty() => {
            Value::List(s.split_whitespace().map(|p| Value::Str(p.into())).collect())
        }
        "split" => Value::List(s.split(text(0)?).map(|p| Value::Str(p.into())).collect()),
        "join" => match args.first() {
            Some(Value::List(items)) => {
                Value::Str(items.iter().map(Value::to_string).collect::<Vec<_>>().join(s))
            }
            _ => return err("join() needs a list"),
        },
        other => return err(format!("'str' object has no attribute '{other}' here")),
    })
}

impl Value {
    fn truthy(&self) -> bool {
        match self {
            Value::None => false,
            Value::Bool(b) => *b,
            Value::Int(i) => *i != 0,
            Value::Float(x) => *x != 0.0,
            Value::Str(s) => !s.is_empty(),
            Value::List(l) => !l.is_empty(),
        }
    }

    fn type_name(&self) -> &'static str {
        match self {
            Value::None => "NoneType",
            Value::Bool(_) => "bool",
            Value::Int(_) => "int",
            Value::Float(_) => "float",
            Value::Str(_) => "str",
            Value::List(_) => "list",
        }
    }

    fn number(&self) -> Option<f64> {
        match self {
            Value::Bool(b) => Some(f64::from(u8::from(*b))),
            Value::Int(i) => Some(*i as f64),
            Value::Float(x) => Some(*x),
            _ => None,
        }
    }

    fn integer(&self) -> Option<i64> {
        match self {
            Value::Bool(b) => Some(i64::from(*b)),
            Value::Int(i) => Some(*i),
            _ => None,
        }
    }

    fn repr(&self) -> String {
        match self {
            Value::Str(s) if s.contains('\'') && !s.contains('"') => format!("\"{s}\""),
            Value::Str(s) => format!("'{}'", s.replace('\\', "\\\\").replace('\'', "\\'")),
            other => other.to_string(),
        }
    }
}

impl fmt::Display for Value {
    /// Python's `str()`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Value::None => f.write_str("None"),
            Value::Bool(true) => f.write_str("True"),
            Value::Bool(false) => f.write_str("False"),
            Value::Int(i) => write!(f, "{i}"),
            Value::Float(x) => f.write_str(&python_float(*x)),
            Value::Str(s) => f.write_str(s),
            Value::List(items) => {
                let parts: Vec<String> = items.iter().map(Value::repr).collect();
                write!(f, "[{}]", parts.join(", "))
            }
        }
    }
}

/// `repr(float)`: the shortest digits that round-trip, fixed notation for exponents −4 to 15.
fn python_float(x: f64) -> String {
    if x.is_nan() {
        return "nan".into();
    }
    if x.is_infinite() {
        return if x > 0.0 { "inf".into() } else { "-inf".into() };
    }
    let scientific = format!("{x:e}");
    let (mantissa, exponent) = scientific.split_once('e').expect("{:e} has an exponent");
    let exponent: i32 = exponent.parse().expect("integer exponent");
    let (sign, mantissa) = mantissa.strip_prefix('-').map_or(("", mantissa), |m| ("-", m));
    let digits: String = mantissa.chars().filter(|c| *c != '.').collect();
    if (-4..16).contains(&exponent) {
        let point = exponent + 1;
        let text = if point <= 0 {
            format!("0.{}{digits}", "0".repeat((-point) as usize))
        } else if point as usize >= digits.len() {
            format!("{digits}{}.0", "0".repeat(point as usize - digits.len()))
        } else {
            format!("{}.{}", &digits[..point as usize], &digits[point as usize..])
        };
        format!("{sign}{text}")
    } else {
        let mantissa = if digits.len() > 1 {
            format!("{}.{}", &digits[..1], &digits[1..])
        } else {
            digits
        };
        format!(
            "{sign}{mantissa}e{}{:02}",
            if exponent < 0 { '-' } else { '+' },
            exponent.abs()
        )
    }
}

fn compare(left: &Value, op: &str, right: &Value) -> Result<bool, ExprError> {
    use std::cmp::Ordering;
    if op == "in" || op == "not in" {
        let found = match right {
            Value::Str(hay) => match left {
                Value::Str(needle) => hay.contains(needle.as_str()),
                other => {
                    return err(format!(
                        "'in <string>' requires string as left operand, not {}",
                        other.type_name()
                    ))
                }
            },
            Value::List(items) => items.iter().any(|i| equal(i, left)),
            other => {
                return err(format!(
                    "argument of type '{}' is not iterable",
                    other.type_name()
                ))
            }
        };
        return Ok(found == (op == "in"));
    }
    if op == "is" || op == "is not" {
        let same = matches!((left, right), (Value::None, Value::None)) || left == right;
        return Ok(same == (op == "is"));
    }
    if op == "==" || op == "!=" {
        return Ok(equal(left, right) == (op == "=="));
    }
    let ordering = match (left, right) {
        (Value::Str(a), Value::Str(b)) => a.cmp(b),
        (a, b) => match (a.number(), b.number()) {
            (Some(x), Some(y)) => x.partial_cmp(&y).unwrap_or(Ordering::Equal),
            _ => {
                return err(format!(
                    "'{op}' not supported between instances of '{}' and '{}'",
                    a.type_name(),
                    b.type_name()
                ))
            }
        },
    };
    Ok(match op {
        "<" => ordering.is_lt(),
        "<=" => ordering.is_le(),
        ">" => ordering.is_gt(),
        _ => ordering.is_ge(),
    })
}

fn equal(a: &Value, b: &Value) -> bool {
    match (a.number(), b.number()) {
        (Some(x), Some(y)) => x == y,
        _ => a == b,
    }
}

fn int_op(a: &Value, b: &Value, op: &str, f: impl Fn(i64, i64) -> i64) -> Result<Value, ExprError> {
    match (a.integer(), b.integer()) {
        (Some(x), Some(y)) => Ok(Value::Int(f(x, y))),
        _ => err(format!(
            "unsupported operand type(s) for {op}: '{}' and '{}'",
            a.type_name(),
            b.type_name()
        )),
    }
}

fn arithmetic(a: &Value, op: &str, b: &Value) -> Result<Value, ExprError> {
    let unsupported = || {
        err(format!(
            "unsupported operand type(s) for {op}: '{}' and '{}'",
            a.type_name(),
            b.type_name()
        ))
    };
    match (a, b, op) {
        (Value::Str(x), Value::Str(y), "+") => return Ok(Value::Str(format!("{x}{y}"))),
        (Value::List(x), Value::List(y), "+") => return Ok(Value::List([x.clone(), y.clone()].concat())),
        (Value::Str(s), n, "*") | (n, Value::Str(s), "*") if n.integer().is_some() => {
            let times = n.integer().unwrap_or(0).max(0) as u64;
            let len = (s.len() as u64).saturating_mul(times);
            // Python would try; a launcher must not allocate gigabytes for one substitution (found by
            // fuzzing: `'a' * 10**10` took the process down).
            if len > MAX_REPEAT_BYTES {
                return err(format!(
                    "{} * {times} makes a string of {len} bytes: more than a launch value may hold ({MAX_REPEAT_BYTES})",
                    quoted(s)
                ));
            }
            return Ok(Value::Str(s.repeat(times as usize)));
        }
        _ => {}
    }
    if let (Some(x), Some(y)) = (a.integer(), b.integer()) {
        let overflow = || ExprError(format!("integer overflow in {x} {op} {y}"));
        return Ok(match op {
            "+" => Value::Int(x.checked_add(y).ok_or_else(overflow)?),
            "-" => Value::Int(x.checked_sub(y).ok_or_else(overflow)?),
            "*" => Value::Int(x.checked_mul(y).ok_or_else(overflow)?),
            "/" if y == 0 => return err("division by zero"),
            "/" => Value::Float(x as f64 / y as f64),
            "//" | "%" if y == 0 => return err("integer division or modulo by zero"),
            "//" => Value::Int(x.div_euclid(y) - i64::from(y < 0 && x.rem_euclid(y) != 0)),
            "%" => Value::Int(x - y * (x.div_euclid(y) - i64::from(y < 0 && x.rem_euclid(y) != 0))),
            "**" if y >= 0 => Value::Int(
                u32::try_from(y)
                    .ok()
                    .and_then(|e| x.checked_pow(e))
                    .ok_or_else(overflow)?,
            ),
            "**" => Value::Float((x as f64).powf(y as f64)),
            _ => return unsupported(),
        });
    }
    let (Some(x), Some(y)) = (a.number(), b.number()) else {
        return unsupported();
    };
    Ok(Value::Float(match op {
        "+" => x + y,
        "-" => x - y,
        "*" => x * y,
        "/" | "//" | "%" if y == 0.0 => return err("float division by zero"),
        "/" => x / y,
        "//" => (x / y).floor(),
        "%" => x - y * (x / y).floor(),
        "**" => x.powf(y),
        _ => return unsupported(),
    }))
}

fn subscript(value: &Value, index: &Value) -> Result<Value, ExprError> {
    let Some(i) = index.integer() else {
        return err(format!("indices must be integers, not {}", index.type_name()));
    };
    let at = |len: usize| -> Result<usize, ExprError> {
        let j = if i < 0 { len as i64 + i } else { i };
        if (0..len as i64).contains(&j) {
            Ok(j as usize)
        } else {
            err("index out of range")
        }
    };
    match value {
        Value::List(items) => Ok(items[at(items.len())?].clone()),
        Value::Str(s) => {
            let chars: Vec<char> = s.chars().collect();
            Ok(Value::Str(chars[at(chars.len())?].to_string()))
        }
        other => err(format!("'{}' object is not subscriptable", other.type_name())),
    }
}

/// Names: `True`/`False`/`None`, `math` constants, qualified (`math.pi`, what Jazzy's default
/// `python_modules: ['math']` allows) or bare (Humble evaluated with math's names in scope).
fn name_value(name: &str) -> Result<Value, ExprError> {
    Ok(match name.strip_prefix("math.").unwrap_or(name) {
        "True" => Value::Bool(true),
        "False" => Value::Bool(false),
        "None" => Value::None,
        "pi" => Value::Float(std::f64::consts::PI),
        "e" => Value::Float(std::f64::consts::E),
        "tau" => Value::Float(std::f64::consts::TAU),
        "inf" => Value::Float(f64::INFINITY),
        "nan" => Value::Float(f64::NAN),
        _ => return err(format!("name '{name}' is not defined")),
    })
}

fn call(name: &str, args: &[Value]) -> Result<Value, ExprError> {
    let number = |i: usize| -> Result<f64, ExprError> {
        args.get(i)
            .and_then(Value::number)
            .ok_or_else(|| ExprError(format!("{name}() needs a number as argument {}", i + 1)))
    };
    let arity = |n: usize| -> Result<(), ExprError> {
        if args.len() == n {
            Ok(())
        } else {
            err(format!("{name}() takes {n} argument(s) ({} given)", args.len()))
        }
    };
    let math = |f: fn(f64) -> f64| -> Result<Value, ExprError> {
        arity(1)?;
        Ok(Value::Float(f(number(0)?)))
    };
    let bare = name.strip_prefix("math.").unwrap_or(name);
    match bare {
        "sqrt" => math(f64::sqrt),
        "sin" => math(f64::sin),
        "cos" => math(f64::cos),
        "tan" => math(f64::tan),
        "asin" => math(f64::asin),
        "acos" => math(f64::acos),
        "atan" => math(f64::atan),
        "exp" => math(f64::exp),
        "fabs" => math(f64::abs),
        "radians" => math(f64::to_radians),
        "degrees" => math(f64::to_degrees),
        "log10" => math(f64::log10),
        "log" if args.len() == 2 => Ok(Value::Float(number(0)?.ln() / number(1)?.ln())),
        "log" => math(f64::ln),
        "atan2" | "pow" | "hypot" => {
            arity(2)?;
            let (y, x) = (number(0)?, number(1)?);
            Ok(Value::Float(match bare {
                "atan2" => y.atan2(x),
                "pow" => y.powf(x),
                _ => y.hypot(x),
            }))
        }
        "floor" | "ceil" | "trunc" => {
            arity(1)?;
            let x = number(0)?;
            Ok(Value::Int(match bare {
                "floor" => x.floor(),
                "ceil" => x.ceil(),
                _ => x.trunc(),
            } as i64))
        }
        _ if name.starts_with("math.") => err(format!("module 'math' has no attribute '{bare}' here")),
        "abs" => {
            arity(1)?;
            match &args[0] {
                Value::Int(i) => Ok(Value::Int(i.abs())),
                other => Ok(Value::Float(other.number().map(f64::abs).ok_or_else(|| {
                    ExprError(format!("bad operand type for abs(): '{}'", other.type_name()))
                })?)),
            }
        }
        "min" | "max" => {
            let items: Vec<Value> = match args {
                [Value::List(items)] => items.clone(),
                _ => args.to_vec(),
            };
            let mut best = items
                .first()
                .cloned()
                .ok_or_else(|| ExprError(format!("{name}() arg is an empty sequence")))?;
            for item in &items[1..] {
                let better = compare(item, if bare == "min" { "<" } else { ">" }, &best)?;
                if better {
                    best = item.clone();
                }
            }
            Ok(best)
        }
        "round" => {
            let x = number(0)?;
            match args.get(1) {
                None => Ok(Value::Int(round_half_even(x) as i64)),
                Some(n) => {
                    let scale = 10f64.powi(n.integer().unwrap_or(0) as i32);
                    Ok(Value::Float(round_half_even(x * scale) / scale))
                }
            }
        }
        "len" => {
            arity(1)?;
            match &args[0] {
                Value::Str(s) => Ok(Value::Int(s.chars().count() as i64)),
                Value::List(l) => Ok(Value::Int(l.len() as i64)),
                other => err(format!("object of type '{}' has no len()", other.type_name())),
            }
        }
        "str" => {
            arity(1)?;
            Ok(Value::Str(args[0].to_string()))
        }
        "bool" => {
            arity(1)?;
            Ok(Value::Bool(args[0].truthy()))
        }
        "int" => {
            arity(1)?;
            match &args[0] {
                Value::Str(s) => s
                    .trim()
                    .parse()
                    .map(Value::Int)
                    .map_err(|_| ExprError(format!("invalid literal for int() with base 10: '{s}'"))),
                Value::Float(x) => Ok(Value::Int(x.trunc() as i64)),
                other => other.integer().map(Value::Int).ok_or_else(|| {
                    ExprError(format!(
                        "int() argument must be a number, not '{}'",
                        other.type_name()
                    ))
                }),
            }
        }
        "float" => {
            arity(1)?;
            match &args[0] {
                Value::Str(s) => s
                    .trim()
                    .to_lowercase()
                    .parse()
                    .map(Value::Float)
                    .map_err(|_| ExprError(format!("could not convert string to float: '{s}'"))),
                other => other.number().map(Value::Float).ok_or_else(|| {
                    ExprError(format!(
                        "float() argument must be a number, not '{}'",
                        other.type_name()
                    ))
                }),
            }
        }
        _ => err(format!("name '{name}' is not defined")),
    }
}

fn round_half_even(x: f64) -> f64 {
    let r = x.round();
    if (x - x.trunc()).abs() == 0.5 {
        2.0 * (x / 2.0).round()
    } else {
        r
    }
}

#[cfg(test)]
mod tests {
    use super::evaluate;

    #[test]
    fn prints_what_python_prints() {
        for (expr, python) in [
            ("1 + 2 * 3", "7"),
            ("7 / 2", "3.5"),
            ("-7 // 2", "-4"),
            ("-7 % 3", "2"),
            ("2 ** 10", "1024"),
            ("2 ** -1", "0.5"),
            ("0.1 + 0.2", "0.30000000000000004"),
            ("1e-5", "1e-05"),
            ("1e16", "1e+16"),
            ("1.5e3", "1500.0"),
            ("math.pi / 2", "1.5707963267948966"),
            ("pi", "3.141592653589793"),
            ("math.radians(180)", "3.141592653589793"),
            ("'true' == 'true'", "True"),
            ("'a' + 'b' if 1 < 2 < 3 else 'c'", "ab"),
            ("not 'false' == 'true' and 0", "0"),
            ("'' or 'fallback'", "fallback"),
            ("'sim' in 'sim_time'", "True"),
            ("3 not in [1, 2]", "True"),
            ("[1, 'a', 2.0]", "[1, 'a', 2.0]"),
            ("round(2.5)", "2"),
            ("round(0.125, 2)", "0.12"),
            ("int('42') + float('0.5')", "42.5"),
            ("max(1, 5, 3) - min([4, 2])", "3"),
            ("'True'.lower() == 'true'", "True"),
            ("'a,b'.split(',')[1].upper()", "B"),
            ("math.sqrt(16)", "4.0"),
        ] {
            assert_eq!(evaluate(expr).as_deref(), Ok(python), "{expr}");
        }
    }

    #[test]
    fn errors_read_like_python() {
        assert_eq!(
            evaluate("undefined_thing + 1").unwrap_err().0,
            "name 'undefined_thing' is not defined"
        );
        assert!(evaluate("1 / 0").unwrap_err().0.contains("division by zero"));
        assert!(evaluate("'a' - 1").unwrap_err().0.contains("unsupported operand"));
        assert!(evaluate("(1 + 2").unwrap_err().0.contains("expected ')'"));
        assert!(evaluate("1 +").is_err());
        assert!(evaluate("'open").unwrap_err().0.contains("unterminated"));
    }

    #[test]
    fn deep_nesting_is_an_error_not_a_stack_overflow() {
        let nested = |n: usize| format!("{}1{}", "(".repeat(n), ")".repeat(n));
        assert_eq!(evaluate(&nested(90)).unwrap(), "1");
        for deep in [
            nested(10_000),
            format!("{}1", "-".repeat(10_000)),
            format!("{}True", "not ".repeat(10_000)),
        ] {
            assert_eq!(
                evaluate(&deep).unwrap_err().0,
                "expression nested more than 300 levels deep"
            );
        }
    }

    #[test]
    fn a_repetition_beyond_16_mib_is_an_error_not_an_allocation() {
        assert_eq!(evaluate("'ab' * 3").unwrap(), "ababab");
        assert_eq!(evaluate("'ab' * -2").unwrap(), "");
        assert_eq!(evaluate("'a' * 16777216").unwrap().len(), 16 << 20);
        let e = evaluate("'a' * 10 ** 10").unwrap_err().0;
        assert_eq!(
            e,
            "'a' * 10000000000 makes a string of 10000000000 bytes: more than a launch value may hold (16777216)"
        );
        assert!(evaluate("3 * 'abcdefghijklmnopqrstuvwxyz' * 9999999")
            .unwrap_err()
            .0
            .starts_with("'abcdefghijklmnopqrst…' * 9999999"));
    }
}
