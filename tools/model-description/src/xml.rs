//! A small element tree over quick-xml, with the line of every element for error messages.

use quick_xml::XmlVersion;
use quick_xml::events::{BytesStart, Event};
use quick_xml::reader::Reader;

use crate::Error;

/// One XML element: its name, attributes in document order, child elements and source line.
#[derive(Debug, Clone)]
pub struct Element {
    /// Local name (namespace prefix removed).
    pub name: String,
    /// Attributes as (local name, unescaped value).
    pub attributes: Vec<(String, String)>,
    /// Child elements, in document order.
    pub children: Vec<Element>,
    /// 1-based line of the start tag.
    pub line: usize,
}

impl Element {
    /// The value of attribute `name`, if present.
    pub fn attr(&self, name: &str) -> Option<&str> {
        self.attributes
            .iter()
            .find(|(k, _)| k == name)
            .map(|(_, v)| v.as_str())
    }

    /// The value of a required attribute, or an error naming element, attribute and line.
    pub fn required(&self, name: &str) -> Result<&str, Error> {
        self.attr(name).ok_or_else(|| {
            Error::at(
                self.line,
                format!("<{}> lacks the required attribute `{name}`", self.name),
            )
        })
    }

    /// The first child element called `name`.
    pub fn child(&self, name: &str) -> Option<&Element> {
        self.children.iter().find(|c| c.name == name)
    }

    /// All child elements called `name`.
    pub fn children_named<'a>(&'a self, name: &'a str) -> impl Iterator<Item = &'a Element> + 'a {
        self.children.iter().filter(move |c| c.name == name)
    }
}

fn local_name(qualified: &str) -> String {
    match qualified.rsplit_once(':') {
        Some((_, local)) => local.to_string(),
        None => qualified.to_string(),
    }
}

/// Deepest element nesting accepted (FMI and SSP files need fewer than ten levels).
pub const MAX_DEPTH: usize = 256;

/// Line numbers of byte offsets that only grow: each byte is counted once.
struct Lines<'a> {
    text: &'a [u8],
    offset: usize,
    line: usize,
}

impl Lines<'_> {
    fn at(&mut self, offset: u64) -> usize {
        let end = (offset as usize).min(self.text.len());
        if end < self.offset {
            // Not expected (quick-xml positions grow), but stay correct if it happens.
            return self.text[..end].iter().filter(|&&b| b == b'\n').count() + 1;
        }
        self.line += self.text[self.offset..end]
            .iter()
            .filter(|&&b| b == b'\n')
            .count();
        self.offset = end;
        self.line
    }
}

fn element(start: &BytesStart, line: usize) -> Result<Element, Error> {
    let mut attributes = Vec::new();
    for attribute in start.attributes() {
        let attribute = attribute.map_err(|e| Error::at(line, format!("malformed attribute: {e}")))?;
        let key = attribute.key.as_ref();
        if key.starts_with("xmlns") {
            continue;
        }
        let value = attribute
            .normalized_value(XmlVersion::Implicit1_0)
            .map_err(|e| Error::at(line, format!("malformed attribute value: {e}")))?;
        attributes.push((local_name(key), value.into_owned()));
    }
    Ok(Element {
        name: local_name(start.name().as_ref()),
        attributes,
        children: Vec::new(),
        line,
    })
}

/// Parses a whole document into its root element.
pub fn parse(text: &str) -> Result<Element, Error> {
    let mut reader = Reader::from_str(text);
    reader.config_mut().trim_text(true);
    let mut lines = Lines {
        text: text.as_bytes(),
        offset: 0,
        line: 1,
    };
    let mut stack: Vec<Element> = Vec::new();
    let mut root: Option<Element> = None;
    loop {
        let offset = reader.buffer_position();
        let line = lines.at(offset);
        let event = match reader.read_event() {
            Ok(event) => event,
            Err(e) => {
                let line = lines.at(reader.error_position());
                return Err(Error::at(line, format!("malformed XML: {e}")));
            }
        };
        match event {
            Event::Start(start) => {
                if stack.len() >= MAX_DEPTH {
                    return Err(Error::at(
                        line,
                        format!("elements nest deeper than {MAX_DEPTH} levels; refused"),
                    ));
                }
                stack.push(element(&start, line)?)
            }
            Event::Empty(start) => {
                let leaf = element(&start, line)?;
                match stack.last_mut() {
                    Some(parent) => parent.children.push(leaf),
                    None if root.is_none() => root = Some(leaf),
                    None => return Err(Error::at(leaf.line, "more than one root element")),
                }
            }
            Event::End(_) => {
                let Some(done) = stack.pop() else {
                    return Err(Error::at(line, "an end tag without a start tag"));
                };
                match stack.last_mut() {
                    Some(parent) => parent.children.push(done),
                    None if root.is_none() => root = Some(done),
                    None => return Err(Error::at(done.line, "more than one root element")),
                }
            }
            Event::Eof => break,
            _ => {}
        }
    }
    if let Some(open) = stack.last() {
        return Err(Error::at(open.line, format!("<{}> is never closed", open.name)));
    }
    root.ok_or_else(|| Error::at(1, "the document has no root element"))
}
