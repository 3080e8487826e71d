//! The parser for the Python-literal header of an `.npy` file.

pub(super) struct Header {
    pub(super) descr: String,
    pub(super) fortran_order: bool,
    pub(super) shape: Vec<usize>,
}

/// A Python literal, as far as NPY headers use them.
#[derive(Debug)]
pub(super) enum PyVal {
    Str(String),
    Bool(bool),
    Int(u64),
    Seq(Vec<PyVal>),
    None,
}

pub(super) struct Lexer<'a> {
    pub(super) s: &'a [u8],
    pub(super) i: usize,
}

impl Lexer<'_> {
    pub(super) fn ws(&mut self) {
        while self.i < self.s.len() && (self.s[self.i] as char).is_ascii_whitespace() {
            self.i += 1;
        }
    }
    pub(super) fn peek(&mut self) -> Option<u8> {
        self.ws();
        self.s.get(self.i).copied()
    }
    pub(super) fn eat(&mut self, c: u8) -> bool {
        if self.peek() == Some(c) {
            self.i += 1;
            true
        } else {
            false
        }
    }
    pub(super) fn expect(&mut self, c: u8) -> Result<(), String> {
        if self.eat(c) {
            Ok(())
        } else {
            Err(format!(
                "malformed header: expected '{}' at byte {}",
                c as char, self.i
            ))
        }
    }
    pub(super) fn value(&mut self) -> Result<PyVal, String> {
        match self.peek() {
            Some(q @ (b'\'' | b'"')) => {
                self.i += 1;
                let mut out = Vec::new();
                loop {
                    match self.s.get(self.i) {
                        None => return Err("malformed header: unterminated string".into()),
                        Some(&b'\\') => {
                            if let Some(&c) = self.s.get(self.i + 1) {
                                out.push(c);
                            }
                            self.i += 2;
                        }
                        Some(&c) if c == q => {
                            self.i += 1;
                            break;
                        }
                        Some(&c) => {
                            out.push(c);
                            self.i += 1;
                        }
                    }
                }
                Ok(PyVal::Str(String::from_utf8_lossy(&out).into_owned()))
            }
            Some(open @ (b'(' | b'[')) => {
                self.i += 1;
                let close = if open == b'(' { b')' } else { b']' };
                let mut items = Vec::new();
                loop {
                    if self.eat(close) {
                        break;
                    }
                    items.push(self.value()?);
                    if !self.eat(b',') {
                        self.expect(close)?;
                        break;
                    }
                }
                Ok(PyVal::Seq(items))
            }
            Some(c) if c.is_ascii_digit() => {
                let st = self.i;
                while self.i < self.s.len() && self.s[self.i].is_ascii_digit() {
                    self.i += 1;
                }
                let txt = String::from_utf8_lossy(&self.s[st..self.i]).into_owned();
                if self.s.get(self.i) == Some(&b'L') {
                    self.i += 1; // Python 2 long suffix
                }
                txt.parse()
                    .map(PyVal::Int)
                    .map_err(|_| format!("malformed header: bad integer '{txt}'"))
            }
            Some(c) if c.is_ascii_alphabetic() => {
                let st = self.i;
                while self.i < self.s.len() && self.s[self.i].is_ascii_alphanumeric() {
                    self.i += 1;
                }
                match &self.s[st..self.i] {
                    b"True" => Ok(PyVal::Bool(true)),
                    b"False" => Ok(PyVal::Bool(false)),
                    b"None" => Ok(PyVal::None),
                    w => Err(format!(
                        "malformed header: unexpected '{}'",
                        String::from_utf8_lossy(w)
                    )),
                }
            }
            _ => Err(format!(
                "malformed header: unexpected input at byte {}",
                self.i
            )),
        }
    }
}

pub(super) fn parse_header(text: &str) -> Result<Header, String> {
    let mut lx = Lexer {
        s: text.as_bytes(),
        i: 0,
    };
    lx.expect(b'{')?;
    let (mut descr, mut fortran, mut shape) = (None, None, None);
    loop {
        if lx.eat(b'}') {
            break;
        }
        let key = match lx.value()? {
            PyVal::Str(k) => k,
            _ => return Err("malformed header: dictionary keys must be strings".into()),
        };
        lx.expect(b':')?;
        let v = lx.value()?;
        match key.as_str() {
            "descr" => {
                descr = Some(match v {
                    PyVal::Str(s) => s,
                    _ => "a structured dtype".to_string(),
                })
            }
            "fortran_order" => match v {
                PyVal::Bool(b) => fortran = Some(b),
                _ => return Err("malformed header: 'fortran_order' is not True or False".into()),
            },
            "shape" => match v {
                PyVal::Seq(items) => {
                    let mut dims = Vec::with_capacity(items.len());
                    for it in items {
                        match it {
                            PyVal::Int(d) => dims.push(
                                usize::try_from(d)
                                    .map_err(|_| "shape dimension too large".to_string())?,
                            ),
                            _ => return Err("malformed header: 'shape' holds a non-integer".into()),
                        }
                    }
                    shape = Some(dims)
                }
                _ => return Err("malformed header: 'shape' is not a tuple".into()),
            },
            _ => {}
        }
        if !lx.eat(b',') {
            lx.expect(b'}')?;
            break;
        }
    }
    Ok(Header {
        descr: descr.ok_or("malformed header: no 'descr'")?,
        fortran_order: fortran.ok_or("malformed header: no 'fortran_order'")?,
        shape: shape.ok_or("malformed header: no 'shape'")?,
    })
}
