//! ROS 2 messages: the `ros2msg` schema (a `.msg` definition followed by its dependencies) and
//! the CDR bytes of MCAP's `cdr` message encoding, as ROS 2's DDS middlewares write them (XCDR1).
//!
//! A message is a 4-byte encapsulation header (`00 00` big-endian, `00 01` little-endian, then
//! two option bytes) and the fields in schema order. Each primitive is aligned to its size (8 for
//! 64-bit types), counted from the end of the header; a string is a u32 length that includes its
//! NUL, then its bytes; a sequence (`T[]`, `T[<=N]`) is a u32 count, then its elements; a fixed
//! array (`T[N]`) has no count; a nested message is its fields inline; a message with no fields
//! is one byte, as ROS 2 writes it.
//!
//! Choices where the wire format leaves room:
//! - `bool` is 0 or 1; any other byte is an error (it most often means the schema does not match
//!   the message).
//! - `char` is unsigned, as ROS 2's type support defines it.
//! - `wstring` is parsed but cannot be passed over: its size on the wire depends on the
//!   middleware that wrote it. A path that lies behind one is a compile error, and decoding that
//!   reaches one is a [`DecodeError`].
//! - Parameter-list CDR (`00 02`, `00 03`) and XCDR2 (`00 06`..`00 0b`) are errors.
//! - [`Schema::visit_numeric`] lists the first [`VISITED_ELEMENTS`] elements of each array and
//!   skips the rest (a 6×6 covariance is listed whole, an image's bytes are not).
//!
//! Compiling paths builds a plan of reads and skips in wire order. A run of fixed-size fields
//! is skipped in one step, by an advance precomputed for each of the 8 alignments its start can
//! have; strings and sequences are skipped by their lengths; nothing after the last wanted field
//! is read. Every length read from a message is checked against the bytes left before it is
//! used, and nothing is allocated while extracting.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::sync::Arc;

use super::decode::{DecodeError, Extractor, FieldPath, LeafKind, PathStep, Schema};

/// How many elements of each array [`Schema::visit_numeric`] lists.
pub const VISITED_ELEMENTS: usize = 64;

/// Deepest nesting of message types accepted, so that walking a schema cannot overflow the stack.
const MAX_NESTING: usize = 100;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Prim {
    Bool,
    Byte,
    Char,
    Int8,
    UInt8,
    Int16,
    UInt16,
    Int32,
    UInt32,
    Int64,
    UInt64,
    Float32,
    Float64,
}

impl Prim {
    fn from_name(name: &str) -> Option<Prim> {
        Some(match name {
            "bool" => Prim::Bool,
            "byte" => Prim::Byte,
            "char" => Prim::Char,
            "int8" => Prim::Int8,
            "uint8" => Prim::UInt8,
            "int16" => Prim::Int16,
            "uint16" => Prim::UInt16,
            "int32" => Prim::Int32,
            "uint32" => Prim::UInt32,
            "int64" => Prim::Int64,
            "uint64" => Prim::UInt64,
            "float32" => Prim::Float32,
            "float64" => Prim::Float64,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Prim::Bool | Prim::Byte | Prim::Char | Prim::Int8 | Prim::UInt8 => 1,
            Prim::Int16 | Prim::UInt16 => 2,
            Prim::Int32 | Prim::UInt32 | Prim::Float32 => 4,
            Prim::Int64 | Prim::UInt64 | Prim::Float64 => 8,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Element {
    Prim(Prim),
    String,
    WString,
    /// A nested message type, by its index in [`Ros2Schema::types`].
    Message(usize),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Arity {
    Single,
    Fixed(u32),
    Bounded(u32),
    Unbounded,
}

impl Arity {
    fn count(self) -> Count {
        match self {
            Arity::Single => Count::Fixed(1),
            Arity::Fixed(n) => Count::Fixed(n),
            Arity::Bounded(n) => Count::Sequence(Some(n)),
            Arity::Unbounded => Count::Sequence(None),
        }
    }
}

#[derive(Debug, Clone, Copy)]
enum Count {
    Fixed(u32),
    /// A u32 count on the wire, with the bound of a bounded sequence.
    Sequence(Option<u32>),
}

#[derive(Debug)]
struct Field {
    name: String,
    element: Element,
    arity: Arity,
}

#[derive(Debug)]
struct MessageType {
    /// `pkg/Type`.
    name: String,
    fields: Vec<Field>,
    /// `builtin_interfaces/Time` (a [`LeafKind::Time`]) or `Duration` (a number): one value in
    /// seconds.
    time: Option<LeafKind>,
    /// How to pass over one value of this type.
    skip: Vec<Skip>,
    /// The fewest bytes a value of this type takes: bounds any count read off the wire.
    min_size: usize,
    /// Whether a wstring lies anywhere inside, so that a value cannot be passed over.
    has_wstring: bool,
}

/// Bytes advanced over a fixed-size run of fields, for each start position modulo 8.
type Advance = [usize; 8];

#[derive(Debug, Clone)]
enum Skip {
    Fixed(Advance),
    String,
    WString,
    PrimSequence { size: usize, bound: Option<u32> },
    Strings(Count),
    Messages { count: Count, element: usize },
}

fn prim_advance(size: usize, count: u32) -> Advance {
    std::array::from_fn(|phase| (size - phase % size) % size + size.saturating_mul(count as usize))
}

fn compose(first: &Advance, then: &Advance) -> Advance {
    std::array::from_fn(|phase| first[phase].saturating_add(then[(phase + first[phase] % 8) % 8]))
}

/// `advance` done `n` times in a row, by repeated squaring.
fn repeat(advance: &Advance, mut n: u32) -> Advance {
    let (mut result, mut power) = ([0; 8], *advance);
    while n > 0 {
        if n & 1 == 1 {
            result = compose(&result, &power);
        }
        power = compose(&power, &power);
        n >>= 1;
    }
    result
}

/// Append a skip, merging consecutive fixed-size runs into one.
fn push_skip(program: &mut Vec<Skip>, skip: Skip) {
    match (program.last_mut(), &skip) {
        (Some(Skip::Fixed(before)), Skip::Fixed(next)) => *before = compose(before, next),
        _ => program.push(skip),
    }
}

/// A parsed `ros2msg` schema; the main type is `types[0]`.
#[derive(Debug, Clone)]
pub struct Ros2Schema {
    types: Arc<Vec<MessageType>>,
}

/// A field as written, before its type name is resolved.
struct RawField {
    name: String,
    element: RawElement,
    arity: Arity,
    line: usize,
}

enum RawElement {
    Known(Element),
    /// `pkg/Type`; a bare `Header` falls back to `std_msgs/Header` when its package has none.
    Named { name: String, header: bool },
}

struct Section {
    name: String,
    package: String,
    fields: Vec<RawField>,
}

impl Section {
    fn new(name: String) -> Section {
        let package = name.split('/').next().unwrap_or("").to_string();
        Section { name, package, fields: Vec::new() }
    }
}

fn is_name(s: &str) -> bool {
    let mut chars = s.chars();
    chars.next().is_some_and(|c| c.is_ascii_alphabetic()) && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// `pkg/Type` or `pkg/msg/Type` as `pkg/Type`.
fn type_name(text: &str) -> Result<String, String> {
    match text.split('/').collect::<Vec<_>>()[..] {
        [pkg, ty] | [pkg, "msg", ty] if is_name(pkg) && is_name(ty) => Ok(format!("{pkg}/{ty}")),
        _ => Err(format!("\"{text}\" is not a message type name (pkg/Type or pkg/msg/Type)")),
    }
}

fn parse_size(text: &str) -> Result<u32, String> {
    text.parse::<u32>().ok().filter(|&n| n > 0).ok_or_else(|| format!("\"{text}\" is not an array or string bound (1 or more)"))
}

fn parse_type(token: &str, package: &str) -> Result<(RawElement, Arity), String> {
    let (base, arity) = match token.find('[') {
        None => (token, Arity::Single),
        Some(open) => {
            let inner = token[open + 1..].strip_suffix(']').ok_or_else(|| format!("\"{token}\": an array type ends with ]"))?;
            let arity = match inner.strip_prefix("<=") {
                _ if inner.is_empty() => Arity::Unbounded,
                Some(bound) => Arity::Bounded(parse_size(bound)?),
                None => Arity::Fixed(parse_size(inner)?),
            };
            (&token[..open], arity)
        }
    };
    let bounded = |kind: &str| base.strip_prefix(kind).and_then(|b| b.strip_prefix("<=")).map(parse_size);
    let element = if let Some(prim) = Prim::from_name(base) {
        RawElement::Known(Element::Prim(prim))
    } else if base == "string" || bounded("string").transpose()?.is_some() {
        RawElement::Known(Element::String)
    } else if base == "wstring" || bounded("wstring").transpose()?.is_some() {
        RawElement::Known(Element::WString)
    } else if is_name(base) {
        RawElement::Named { name: format!("{package}/{base}"), header: base == "Header" }
    } else {
        RawElement::Named { name: type_name(base)?, header: false }
    };
    Ok((element, arity))
}

/// One line of a definition, comment removed: a field, or `None` for a constant (not on the
/// wire). A default value after the name is not on the wire either, and is ignored.
fn parse_line(line: &str, package: &str, number: usize) -> Result<Option<RawField>, String> {
    let (type_token, rest) = line.split_once(char::is_whitespace).ok_or("a field needs a type and a name")?;
    let rest = rest.trim_start();
    let name_end = rest.find(|c: char| c.is_whitespace() || c == '=').unwrap_or(rest.len());
    let (name, after) = rest.split_at(name_end);
    if !is_name(name) {
        return Err(format!("\"{name}\" is not a field name (letters, digits and _, starting with a letter)"));
    }
    let (element, arity) = parse_type(type_token, package)?;
    if let Some(value) = after.trim_start().strip_prefix('=') {
        if arity != Arity::Single || matches!(element, RawElement::Named { .. }) {
            return Err(format!("constant {name} must have a primitive type, not {type_token}"));
        }
        if value.trim().is_empty() {
            return Err(format!("constant {name} has no value"));
        }
        return Ok(None);
    }
    Ok(Some(RawField { name: name.to_string(), element, arity, line: number }))
}

fn builtin_time(name: &str) -> Option<Vec<Field>> {
    matches!(name, "builtin_interfaces/Time" | "builtin_interfaces/Duration").then(|| {
        vec![
            Field { name: "sec".into(), element: Element::Prim(Prim::Int32), arity: Arity::Single },
            Field { name: "nanosec".into(), element: Element::Prim(Prim::UInt32), arity: Arity::Single },
        ]
    })
}

fn time_kind(name: &str, fields: &[Field]) -> Option<LeafKind> {
    let kind = match name {
        "builtin_interfaces/Time" => LeafKind::Time,
        "builtin_interfaces/Duration" => LeafKind::Number,
        _ => return None,
    };
    let single = |f: &Field, prims: &[Prim]| f.arity == Arity::Single && prims.iter().any(|&p| f.element == Element::Prim(p));
    match fields {
        [sec, nanosec] if sec.name == "sec" && nanosec.name == "nanosec" => {
            (single(sec, &[Prim::Int32, Prim::UInt32]) && single(nanosec, &[Prim::UInt32])).then_some(kind)
        }
        _ => None,
    }
}

/// Parse a `ros2msg` schema: the definition of `schema_name` (`pkg/msg/Type` or `pkg/Type`),
/// then each dependency after a line of `=` and a `MSG: pkg/Type` line. `builtin_interfaces/Time`
/// and `Duration` are known without their definitions. An error names the line.
pub fn parse_schema(schema_name: &str, text: &str) -> Result<Ros2Schema, String> {
    let root = schema_name.trim();
    let root = type_name(root).unwrap_or_else(|_| root.to_string());
    let mut sections = vec![Section::new(root)];
    let mut after_separator = false;
    for (index, raw) in text.lines().enumerate() {
        let number = index + 1;
        let line = raw.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let at_line = |why: String| format!("schema {schema_name}, line {number} (\"{}\"): {why}", raw.trim());
        if line.len() >= 3 && line.bytes().all(|b| b == b'=') {
            after_separator = true;
        } else if after_separator {
            let name = line.strip_prefix("MSG:").ok_or_else(|| at_line("expected MSG: pkg/Type after the line of =".into()))?;
            sections.push(Section::new(type_name(name.trim()).map_err(at_line)?));
            after_separator = false;
        } else {
            let section = sections.last_mut().expect("the main type's section is always there");
            if let Some(field) = parse_line(line, &section.package, number).map_err(at_line)? {
                section.fields.push(field);
            }
        }
    }
    if after_separator {
        return Err(format!("schema {schema_name}: it ends with a line of = and no MSG: pkg/Type after it"));
    }
    resolve(schema_name, sections)
}

fn resolve(schema_name: &str, mut sections: Vec<Section>) -> Result<Ros2Schema, String> {
    let mut index: BTreeMap<String, usize> = BTreeMap::new();
    for (i, section) in sections.iter().enumerate() {
        // A repeated definition of a type is the same type; the first one counts.
        index.entry(section.name.clone()).or_insert(i);
    }
    let mut types = Vec::with_capacity(sections.len());
    for i in 0..sections.len() {
        let mut fields = Vec::new();
        for raw in std::mem::take(&mut sections[i].fields) {
            let element = match raw.element {
                RawElement::Known(element) => element,
                RawElement::Named { name, header } => {
                    let name = if header && !index.contains_key(&name) { "std_msgs/Header".to_string() } else { name };
                    if !index.contains_key(&name) && builtin_time(&name).is_some() {
                        index.insert(name.clone(), sections.len());
                        sections.push(Section::new(name.clone()));
                    }
                    let found = index.get(&name).ok_or_else(|| {
                        format!(
                            "schema {schema_name}, line {}: field {} of {} has type {name}, which the schema does not define (no MSG: {name} section)",
                            raw.line, raw.name, sections[i].name
                        )
                    })?;
                    Element::Message(*found)
                }
            };
            fields.push(Field { name: raw.name, element, arity: raw.arity });
        }
        let name = sections[i].name.clone();
        let fields = if fields.is_empty() { builtin_time(&name).unwrap_or(fields) } else { fields };
        types.push(MessageType { time: time_kind(&name, &fields), name, fields, skip: Vec::new(), min_size: 0, has_wstring: false });
    }
    let mut state = vec![Layout::Pending; types.len()];
    lay_out(&mut types, 0, &mut state, 0)?;
    Ok(Ros2Schema { types: Arc::new(types) })
}

#[derive(Clone, Copy, PartialEq)]
enum Layout {
    Pending,
    InProgress,
    Done,
}

/// Work out how to skip type `i` and its dependencies, depth first; a type that contains
/// itself, or types nested too deep, are errors.
fn lay_out(types: &mut [MessageType], i: usize, state: &mut [Layout], depth: usize) -> Result<(), String> {
    match state[i] {
        Layout::Done => return Ok(()),
        Layout::InProgress => return Err(format!("message type {} contains itself", types[i].name)),
        Layout::Pending if depth > MAX_NESTING => return Err(format!("message types nest more than {MAX_NESTING} deep")),
        Layout::Pending => state[i] = Layout::InProgress,
    }
    let dependencies: Vec<usize> =
        types[i].fields.iter().filter_map(|f| if let Element::Message(j) = f.element { Some(j) } else { None }).collect();
    for j in dependencies {
        lay_out(types, j, state, depth + 1)?;
    }
    let mut skip = Vec::new();
    if types[i].fields.is_empty() {
        push_skip(&mut skip, Skip::Fixed(prim_advance(1, 1)));
    }
    for field in &types[i].fields {
        for s in field_skip(types, field) {
            push_skip(&mut skip, s);
        }
    }
    let fields = &types[i].fields;
    let min_size = fields.iter().map(|f| field_min_size(types, f)).fold(1.min(fields.len() ^ 1), usize::saturating_add);
    let has_wstring = fields.iter().any(|f| element_has_wstring(types, f.element));
    let t = &mut types[i];
    (t.skip, t.min_size, t.has_wstring) = (skip, min_size, has_wstring);
    state[i] = Layout::Done;
    Ok(())
}

fn element_min_size(types: &[MessageType], element: Element) -> usize {
    match element {
        Element::Prim(p) => p.size(),
        Element::String | Element::WString => 4,
        Element::Message(j) => types[j].min_size,
    }
}

fn field_min_size(types: &[MessageType], field: &Field) -> usize {
    match field.arity {
        Arity::Single => element_min_size(types, field.element),
        Arity::Fixed(n) => element_min_size(types, field.element).saturating_mul(n as usize),
        Arity::Bounded(_) | Arity::Unbounded => 4,
    }
}

fn element_has_wstring(types: &[MessageType], element: Element) -> bool {
    match element {
        Element::WString => true,
        Element::Message(j) => types[j].has_wstring,
        Element::Prim(_) | Element::String => false,
    }
}

/// How to pass over one field (its type's skips already worked out).
fn field_skip(types: &[MessageType], field: &Field) -> Vec<Skip> {
    match (field.element, field.arity.count()) {
        (Element::Prim(p), Count::Fixed(n)) => vec![Skip::Fixed(prim_advance(p.size(), n))],
        (Element::Prim(p), Count::Sequence(bound)) => vec![Skip::PrimSequence { size: p.size(), bound }],
        (Element::String, Count::Fixed(1)) => vec![Skip::String],
        (Element::WString, Count::Fixed(1)) => vec![Skip::WString],
        (Element::String | Element::WString, count) => vec![Skip::Strings(count)],
        (Element::Message(j), Count::Fixed(1)) => types[j].skip.clone(),
        (Element::Message(j), Count::Fixed(n)) => match types[j].skip.as_slice() {
            [Skip::Fixed(one)] => vec![Skip::Fixed(repeat(one, n))],
            _ => vec![Skip::Messages { count: Count::Fixed(n), element: j }],
        },
        (Element::Message(j), count) => vec![Skip::Messages { count, element: j }],
    }
}

/// Where one read value goes: `out[out] = value`, or, for the nanoseconds of a time,
/// `out[out] += value · 1e-9` after its seconds.
#[derive(Debug, Clone, Copy)]
struct Target {
    out: usize,
    nanos: bool,
}

/// What the compiled paths want of one value of the schema: its own value (a primitive), some of
/// its fields (a message), some of its elements (an array).
#[derive(Default)]
struct Need {
    targets: Vec<Target>,
    fields: BTreeMap<usize, Need>,
    elements: BTreeMap<u32, Need>,
}

#[derive(Debug)]
enum Op {
    Skip { skip: Skip, field: Box<str> },
    Read { prim: Prim, targets: Box<[Target]>, field: Box<str> },
    PrimArray { prim: Prim, count: Count, picks: Box<[(u32, Box<[Target]>)]>, skip_rest: bool, field: Box<str> },
    MessageArray { element: usize, count: Count, picks: Box<[(u32, Box<[Op]>)]>, skip_rest: bool, field: Box<str> },
}

fn push_op(ops: &mut Vec<Op>, op: Op) {
    match (ops.last_mut(), op) {
        (Some(Op::Skip { skip: Skip::Fixed(before), .. }), Op::Skip { skip: Skip::Fixed(next), .. }) => *before = compose(before, &next),
        (_, op) => ops.push(op),
    }
}

fn join(prefix: &str, name: &str) -> String {
    if prefix.is_empty() { name.to_string() } else { format!("{prefix}.{name}") }
}

impl Ros2Schema {
    /// Add the wants of `path` (the `out`-th) to `need`.
    fn add_path(&self, need: &mut Need, path: &FieldPath, out: usize) -> Result<(), String> {
        let bad = |why: String| format!("field path \"{path}\": {why}");
        let (mut ty, mut need, mut at) = (0, need, String::new());
        let mut steps = path.steps.iter().peekable();
        loop {
            let t = &self.types[ty];
            let name = match steps.next() {
                None => return self.add_time(ty, need, out).map_err(bad),
                Some(PathStep::Index(_)) => return Err(bad(format!("{at} is a {}, not an array", t.name))),
                Some(PathStep::Field(name)) => name,
            };
            let Some(index) = t.fields.iter().position(|f| &f.name == name) else {
                let names: Vec<&str> = t.fields.iter().map(|f| f.name.as_str()).collect();
                let level = if at.is_empty() { String::new() } else { format!(" (at {at})") };
                return Err(bad(format!("{} has no field \"{name}\"{level}; its fields are: {}", t.name, names.join(", "))));
            };
            let field = &t.fields[index];
            at = join(&at, name);
            need = need.fields.entry(index).or_default();
            if field.arity != Arity::Single {
                let Some(PathStep::Index(i)) = steps.peek() else {
                    return Err(bad(format!("{at} is an array; name an element, e.g. {at}[0]")));
                };
                let i = u32::try_from(*i).map_err(|_| bad(format!("{at}[{i}] is beyond any array's length")))?;
                if let Arity::Fixed(n) | Arity::Bounded(n) = field.arity {
                    if i >= n {
                        return Err(bad(format!("{at} has at most {n} elements, so [{i}] is never there")));
                    }
                }
                steps.next();
                at = format!("{at}[{i}]");
                need = need.elements.entry(i).or_default();
            }
            match field.element {
                Element::Message(j) => ty = j,
                Element::Prim(_) if steps.peek().is_none() => {
                    need.targets.push(Target { out, nanos: false });
                    return Ok(());
                }
                Element::Prim(_) => return Err(bad(format!("{at} is a number and has no fields"))),
                Element::String | Element::WString => {
                    return Err(bad(format!("{at} is a string; only numbers, bools and times can be extracted")))
                }
            }
        }
    }

    /// A path that ends at a message: a time is its seconds, a header its stamp.
    fn add_time(&self, ty: usize, need: &mut Need, out: usize) -> Result<(), String> {
        let t = &self.types[ty];
        if t.time.is_some() {
            need.fields.entry(0).or_default().targets.push(Target { out, nanos: false });
            need.fields.entry(1).or_default().targets.push(Target { out, nanos: true });
            return Ok(());
        }
        let stamp = t.fields.iter().position(|f| {
            f.name == "stamp" && f.arity == Arity::Single && matches!(f.element, Element::Message(j) if self.types[j].time == Some(LeafKind::Time))
        });
        match (t.name.as_str(), stamp) {
            ("std_msgs/Header", Some(i)) => {
                let Element::Message(j) = t.fields[i].element else { return Ok(()) };
                self.add_time(j, need.fields.entry(i).or_default(), out)
            }
            _ => {
                let names: Vec<&str> = t.fields.iter().map(|f| f.name.as_str()).collect();
                Err(format!("it ends at a {} message (fields: {}); name one of its fields", t.name, names.join(", ")))
            }
        }
    }

    /// Append the plan for the fields of type `ty` that `need` wants; `more_after` says whether
    /// anything after this value is wanted, so the value must be read to its end.
    fn plan_fields(&self, ty: usize, need: &Need, prefix: &str, more_after: bool, ops: &mut Vec<Op>) -> Result<(), String> {
        let last_wanted = need.fields.keys().next_back().copied();
        for (i, field) in self.types[ty].fields.iter().enumerate() {
            let later = more_after || last_wanted.is_some_and(|last| i < last);
            let path = join(prefix, &field.name);
            match need.fields.get(&i) {
                Some(wanted) => self.plan_field(field, wanted, &path, later, ops)?,
                None if later => self.plan_skip(field, &path, ops)?,
                None => break,
            }
        }
        Ok(())
    }

    fn plan_skip(&self, field: &Field, path: &str, ops: &mut Vec<Op>) -> Result<(), String> {
        if element_has_wstring(&self.types, field.element) {
            return Err(format!("the fields wanted come after {path}, which holds a wstring: its size on the wire depends on the middleware that wrote it, so it cannot be passed over"));
        }
        for skip in field_skip(&self.types, field) {
            push_op(ops, Op::Skip { skip, field: path.into() });
        }
        Ok(())
    }

    fn plan_field(&self, field: &Field, need: &Need, path: &str, more_after: bool, ops: &mut Vec<Op>) -> Result<(), String> {
        let count = field.arity.count();
        match (field.element, field.arity) {
            (Element::Prim(prim), Arity::Single) => push_op(ops, Op::Read { prim, targets: need.targets.clone().into(), field: path.into() }),
            (Element::Message(j), Arity::Single) => self.plan_fields(j, need, path, more_after, ops)?,
            (Element::Prim(prim), _) => {
                let picks = need.elements.iter().map(|(&i, n)| (i, n.targets.clone().into())).collect();
                push_op(ops, Op::PrimArray { prim, count, picks, skip_rest: more_after, field: path.into() });
            }
            (Element::Message(j), _) => {
                let last = need.elements.keys().next_back().copied();
                let mut picks = Vec::new();
                for (&i, wanted) in &need.elements {
                    let mut element_ops = Vec::new();
                    self.plan_fields(j, wanted, &format!("{path}[{i}]"), more_after || Some(i) != last, &mut element_ops)?;
                    picks.push((i, element_ops.into()));
                }
                let skips_elements = more_after || need.elements.keys().enumerate().any(|(k, &i)| k as u32 != i);
                if skips_elements && self.types[j].has_wstring {
                    return self.plan_skip(field, path, ops);
                }
                push_op(ops, Op::MessageArray { element: j, count, picks: picks.into(), skip_rest: more_after, field: path.into() });
            }
            (Element::String | Element::WString, _) => self.plan_skip(field, path, ops)?,
        }
        Ok(())
    }

    fn read_time(&self, ty: usize, cursor: &mut Cursor, field: &str) -> Result<f64, DecodeError> {
        let Element::Prim(sec) = self.types[ty].fields[0].element else { return Ok(f64::NAN) };
        let mut seconds = cursor.prim(sec, field)?;
        seconds += cursor.prim(Prim::UInt32, field)? * 1e-9;
        Ok(seconds)
    }

    fn visit_message(&self, ty: usize, cursor: &mut Cursor, path: &mut String, visit: &mut dyn FnMut(&str, LeafKind, f64)) -> Result<(), DecodeError> {
        let t = &self.types[ty];
        if let Some(kind) = t.time {
            let seconds = self.read_time(ty, cursor, path)?;
            visit(path, kind, seconds);
            return Ok(());
        }
        if t.fields.is_empty() {
            return cursor.skip_all(&t.skip, &self.types, path);
        }
        for field in &t.fields {
            let len = path.len();
            if len > 0 {
                path.push('.');
            }
            path.push_str(&field.name);
            if field.arity == Arity::Single {
                self.visit_value(field.element, cursor, path, visit)?;
            } else {
                let n = cursor.count(field.arity.count(), element_min_size(&self.types, field.element), path)?;
                let listed = n.min(VISITED_ELEMENTS);
                for i in 0..listed {
                    let len = path.len();
                    let _ = write!(path, "[{i}]");
                    self.visit_value(field.element, cursor, path, visit)?;
                    path.truncate(len);
                }
                self.skip_elements(field.element, n - listed, cursor, path)?;
            }
            path.truncate(len);
        }
        Ok(())
    }

    fn visit_value(&self, element: Element, cursor: &mut Cursor, path: &mut String, visit: &mut dyn FnMut(&str, LeafKind, f64)) -> Result<(), DecodeError> {
        match element {
            Element::Prim(prim) => {
                let value = cursor.prim(prim, path)?;
                visit(path, if prim == Prim::Bool { LeafKind::Bool } else { LeafKind::Number }, value);
                Ok(())
            }
            Element::String => cursor.skip(&Skip::String, &self.types, path),
            Element::WString => cursor.skip(&Skip::WString, &self.types, path),
            Element::Message(j) => self.visit_message(j, cursor, path, visit),
        }
    }

    fn skip_elements(&self, element: Element, n: usize, cursor: &mut Cursor, field: &str) -> Result<(), DecodeError> {
        match element {
            Element::Prim(p) => cursor.advance(p.size().saturating_mul(n), field),
            Element::String => (0..n).try_for_each(|_| cursor.skip(&Skip::String, &self.types, field)),
            Element::WString if n > 0 => cursor.skip(&Skip::WString, &self.types, field),
            Element::WString => Ok(()),
            Element::Message(j) => (0..n).try_for_each(|_| cursor.skip_all(&self.types[j].skip, &self.types, field)),
        }
    }
}

impl Schema for Ros2Schema {
    fn compile(&self, paths: &[FieldPath]) -> Result<Box<dyn Extractor>, String> {
        let mut need = Need::default();
        for (out, path) in paths.iter().enumerate() {
            self.add_path(&mut need, path, out)?;
        }
        let mut ops = Vec::new();
        self.plan_fields(0, &need, "", false, &mut ops)?;
        Ok(Box::new(Ros2Extractor { types: Arc::clone(&self.types), ops, paths: paths.len() }))
    }

    fn visit_numeric(&self, message: &[u8], visit: &mut dyn FnMut(&str, LeafKind, f64)) -> Result<(), DecodeError> {
        let mut cursor = Cursor::new(message)?;
        self.visit_message(0, &mut cursor, &mut String::new(), visit)
    }
}

struct Ros2Extractor {
    types: Arc<Vec<MessageType>>,
    ops: Vec<Op>,
    paths: usize,
}

fn store(out: &mut [f64], targets: &[Target], value: f64) {
    for t in targets {
        if t.nanos {
            out[t.out] += value * 1e-9;
        } else {
            out[t.out] = value;
        }
    }
}

impl Ros2Extractor {
    fn run(&self, ops: &[Op], cursor: &mut Cursor, out: &mut [f64]) -> Result<(), DecodeError> {
        for op in ops {
            match op {
                Op::Skip { skip, field } => cursor.skip(skip, &self.types, field)?,
                Op::Read { prim, targets, field } => store(out, targets, cursor.prim(*prim, field)?),
                Op::PrimArray { prim, count, picks, skip_rest, field } => {
                    let size = prim.size();
                    let n = cursor.count(*count, size, field)?;
                    if n == 0 {
                        continue;
                    }
                    cursor.align(size);
                    let start = cursor.pos;
                    for (i, targets) in picks.iter().take_while(|(i, _)| (*i as usize) < n) {
                        cursor.pos = start + *i as usize * size;
                        store(out, targets, cursor.prim(*prim, field)?);
                    }
                    if *skip_rest {
                        cursor.pos = start;
                        cursor.advance(n * size, field)?;
                    }
                }
                Op::MessageArray { element, count, picks, skip_rest, field } => {
                    let t = &self.types[*element];
                    let n = cursor.count(*count, t.min_size, field)?;
                    let mut next = 0;
                    for (i, element_ops) in picks.iter().take_while(|(i, _)| (*i as usize) < n) {
                        for _ in next..*i as usize {
                            cursor.skip_all(&t.skip, &self.types, field)?;
                        }
                        self.run(element_ops, cursor, out)?;
                        next = *i as usize + 1;
                    }
                    if *skip_rest {
                        for _ in next..n {
                            cursor.skip_all(&t.skip, &self.types, field)?;
                        }
                    }
                }
            }
        }
        Ok(())
    }
}

impl Extractor for Ros2Extractor {
    fn extract(&self, message: &[u8], out: &mut [f64]) -> Result<(), DecodeError> {
        if out.len() != self.paths {
            return Err(DecodeError::new(0, "", format!("{} output slots for {} compiled paths", out.len(), self.paths)));
        }
        out.fill(f64::NAN);
        let mut cursor = Cursor::new(message)?;
        self.run(&self.ops, &mut cursor, out)
    }
}

/// A read position in one message. `pos` counts from the start of the message, header included;
/// alignment counts from the end of the header.
struct Cursor<'a> {
    bytes: &'a [u8],
    pos: usize,
    little: bool,
}

impl<'a> Cursor<'a> {
    fn new(message: &'a [u8]) -> Result<Cursor<'a>, DecodeError> {
        let Some(&[zero, kind, _, _]) = message.first_chunk::<4>() else {
            return Err(DecodeError::new(0, "", format!("the message is {} bytes; a CDR message starts with a 4-byte encapsulation header", message.len())));
        };
        let little = match (zero, kind) {
            (0, 0) => false,
            (0, 1) => true,
            (0, 2 | 3) => return Err(DecodeError::new(1, "", "parameter-list CDR (encapsulation 0x00 0x02/0x03) is not supported")),
            (0, 6..=11) => return Err(DecodeError::new(1, "", format!("XCDR2 encapsulation 0x00 0x{kind:02x} is not supported; ROS 2 writes plain CDR (0x00 0x01)"))),
            _ => {
                return Err(DecodeError::new(0, "", format!(
                    "unknown encapsulation header 0x{zero:02x} 0x{kind:02x}; expected 0x00 0x00 (CDR big-endian) or 0x00 0x01 (CDR little-endian)"
                )))
            }
        };
        Ok(Cursor { bytes: message, pos: 4, little })
    }

    fn align(&mut self, size: usize) {
        self.pos += (size - (self.pos - 4) % size) % size;
    }

    fn take(&mut self, n: usize, field: &str) -> Result<&'a [u8], DecodeError> {
        let len = self.bytes.len();
        match self.pos.checked_add(n).filter(|&end| end <= len) {
            Some(end) => {
                let taken = &self.bytes[self.pos..end];
                self.pos = end;
                Ok(taken)
            }
            None => Err(DecodeError::new(self.pos, field, format!("the message ends at byte {len}, but {n} more bytes are needed here"))),
        }
    }

    fn advance(&mut self, n: usize, field: &str) -> Result<(), DecodeError> {
        self.take(n, field).map(|_| ())
    }

    fn word<const N: usize>(&self, bytes: &[u8]) -> [u8; N] {
        let mut word = [0; N];
        word.copy_from_slice(bytes);
        if !self.little {
            word.reverse();
        }
        word
    }

    fn prim(&mut self, prim: Prim, field: &str) -> Result<f64, DecodeError> {
        let size = prim.size();
        self.align(size);
        let at = self.pos;
        let b = self.take(size, field)?;
        Ok(match prim {
            Prim::Bool => match b[0] {
                0 => 0.0,
                1 => 1.0,
                other => return Err(DecodeError::new(at, field, format!("a bool is 0x{other:02x}, not 0 or 1 (does the schema match the message?)"))),
            },
            Prim::Byte | Prim::Char | Prim::UInt8 => b[0] as f64,
            Prim::Int8 => b[0] as i8 as f64,
            Prim::Int16 => i16::from_le_bytes(self.word(b)) as f64,
            Prim::UInt16 => u16::from_le_bytes(self.word(b)) as f64,
            Prim::Int32 => i32::from_le_bytes(self.word(b)) as f64,
            Prim::UInt32 => u32::from_le_bytes(self.word(b)) as f64,
            Prim::Int64 => i64::from_le_bytes(self.word(b)) as f64,
            Prim::UInt64 => u64::from_le_bytes(self.word(b)) as f64,
            Prim::Float32 => f32::from_le_bytes(self.word(b)) as f64,
            Prim::Float64 => f64::from_le_bytes(self.word(b)),
        })
    }

    fn u32(&mut self, field: &str) -> Result<usize, DecodeError> {
        self.align(4);
        let b = self.take(4, field)?;
        Ok(u32::from_le_bytes(self.word(b)) as usize)
    }

    /// The number of elements of an array, checked against the bytes left: `n` elements of at
    /// least `min_size` bytes each must fit.
    fn count(&mut self, count: Count, min_size: usize, field: &str) -> Result<usize, DecodeError> {
        let at = self.pos;
        let n = match count {
            Count::Fixed(n) => n as usize,
            Count::Sequence(bound) => {
                let n = self.u32(field)?;
                if let Some(bound) = bound.filter(|&b| n > b as usize) {
                    return Err(DecodeError::new(at, field, format!("the sequence holds {n} elements, more than its bound of {bound}")));
                }
                n
            }
        };
        let left = self.bytes.len().saturating_sub(self.pos);
        if n.saturating_mul(min_size) > left {
            return Err(DecodeError::new(at, field, format!("{n} elements of at least {min_size} bytes each do not fit in the {left} bytes left")));
        }
        Ok(n)
    }

    fn skip(&mut self, skip: &Skip, types: &[MessageType], field: &str) -> Result<(), DecodeError> {
        match skip {
            Skip::Fixed(advance) => self.advance(advance[(self.pos - 4) % 8], field),
            Skip::String => {
                let len = self.u32(field)?;
                self.advance(len, field)
            }
            Skip::WString => Err(DecodeError::new(self.pos, field, "a wstring cannot be decoded: its size on the wire depends on the middleware that wrote it")),
            Skip::PrimSequence { size, bound } => {
                let n = self.count(Count::Sequence(*bound), *size, field)?;
                if n > 0 {
                    self.align(*size);
                }
                self.advance(n * size, field)
            }
            Skip::Strings(count) => {
                let n = self.count(*count, 4, field)?;
                (0..n).try_for_each(|_| self.skip(&Skip::String, types, field))
            }
            Skip::Messages { count, element } => {
                let t = &types[*element];
                let n = self.count(*count, t.min_size, field)?;
                (0..n).try_for_each(|_| self.skip_all(&t.skip, types, field))
            }
        }
    }

    fn skip_all(&mut self, skips: &[Skip], types: &[MessageType], field: &str) -> Result<(), DecodeError> {
        skips.iter().try_for_each(|s| self.skip(s, types, field))
    }
}
