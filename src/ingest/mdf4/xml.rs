//! The little of XML that MDF4 MD blocks need: the text of an element, the `<e name="...">`
//! properties of `<common_properties>`. Tolerant by design: a comment block that is not
//! well-formed XML gives what can be found in it, never an error (it is metadata, not data).

/// The text of the first `<TX>` element, else the whole text content with the tags removed;
/// entities decoded, blanks trimmed.
pub fn main_text(xml: &str) -> String {
    match element_text(xml, "TX") {
        Some(text) => text,
        None => unescape(&strip_tags(xml)).trim().to_string(),
    }
}

/// The text of the first element named `tag` (`<tag>` or `<tag attr=...>`), unescaped and
/// trimmed; `None` when there is none (`<tag/>` is an empty text).
pub fn element_text(xml: &str, tag: &str) -> Option<String> {
    let mut at = 0;
    while let Some(found) = xml[at..].find(&format!("<{tag}")) {
        let start = at + found + 1 + tag.len();
        let rest = &xml[start..];
        let close = rest.find('>')?;
        // `<TXfoo>` is another element.
        if !rest.starts_with(['>', ' ', '/', '\t', '\n', '\r']) {
            at = start;
            continue;
        }
        if rest[..close].ends_with('/') {
            return Some(String::new());
        }
        let body = &rest[close + 1..];
        let end = body.find(&format!("</{tag}")).unwrap_or(body.len());
        return Some(unescape(&strip_cdata(&body[..end])).trim().to_string());
    }
    None
}

/// The `<e name="NAME">VALUE</e>` entries (as `common_properties` holds them), in order.
pub fn properties(xml: &str) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut at = 0;
    while let Some(found) = xml[at..].find("<e ") {
        let start = at + found + 3;
        let rest = &xml[start..];
        let Some(close) = rest.find('>') else { break };
        let attrs = &rest[..close];
        at = start + close + 1;
        let Some(name) = attribute(attrs, "name") else {
            continue;
        };
        if attrs.ends_with('/') {
            out.push((name, String::new()));
            continue;
        }
        let body = &xml[at..];
        let end = body.find("</e>").unwrap_or(body.len());
        out.push((
            name,
            unescape(&strip_cdata(&body[..end])).trim().to_string(),
        ));
        at += end;
    }
    out
}

/// The value of attribute `name` in an element's attribute text.
fn attribute(attrs: &str, name: &str) -> Option<String> {
    let mut at = 0;
    while let Some(found) = attrs[at..].find(name) {
        let start = at + found;
        let before_ok = start == 0 || attrs.as_bytes()[start - 1].is_ascii_whitespace();
        let rest = attrs[start + name.len()..].trim_start();
        at = start + name.len();
        if !before_ok {
            continue;
        }
        let Some(rest) = rest.strip_prefix('=') else {
            continue;
        };
        let rest = rest.trim_start();
        let quote = rest.chars().next()?;
        if quote != '"' && quote != '\'' {
            return None;
        }
        let value = &rest[1..];
        let end = value.find(quote)?;
        return Some(unescape(&value[..end]));
    }
    None
}

fn strip_cdata(text: &str) -> String {
    match text
        .trim()
        .strip_prefix("<![CDATA[")
        .and_then(|t| t.strip_suffix("]]>"))
    {
        Some(inner) => escape_amp(inner),
        None => text.to_string(),
    }
}

/// CDATA is literal: escape its `&` so that [`unescape`] leaves it as it is.
fn escape_amp(text: &str) -> String {
    text.replace('&', "&amp;")
}

fn strip_tags(xml: &str) -> String {
    let mut out = String::with_capacity(xml.len());
    let mut in_tag = false;
    for c in xml.chars() {
        match c {
            '<' => in_tag = true,
            '>' if in_tag => {
                in_tag = false;
                out.push(' ');
            }
            _ if !in_tag => out.push(c),
            _ => {}
        }
    }
    out.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// Decode the five named entities and numeric character references.
pub fn unescape(text: &str) -> String {
    if !text.contains('&') {
        return text.to_string();
    }
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(i) = rest.find('&') {
        out.push_str(&rest[..i]);
        rest = &rest[i..];
        // An entity is short; the `;` is looked for among the next bytes only.
        let Some(end) = rest.as_bytes()[..rest.len().min(12)]
            .iter()
            .position(|&b| b == b';')
        else {
            out.push('&');
            rest = &rest[1..];
            continue;
        };
        let entity = &rest[1..end];
        let decoded = match entity {
            "amp" => Some('&'),
            "lt" => Some('<'),
            "gt" => Some('>'),
            "quot" => Some('"'),
            "apos" => Some('\''),
            _ => entity
                .strip_prefix("#x")
                .or_else(|| entity.strip_prefix("#X"))
                .and_then(|h| u32::from_str_radix(h, 16).ok())
                .or_else(|| entity.strip_prefix('#').and_then(|d| d.parse::<u32>().ok()))
                .and_then(char::from_u32),
        };
        match decoded {
            Some(c) => {
                out.push(c);
                rest = &rest[end + 1..];
            }
            None => {
                out.push('&');
                rest = &rest[1..];
            }
        }
    }
    out.push_str(rest);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_what_asammdf_and_loggers_write() {
        let hd = "<HDcomment>\n<TX>brake &amp; test</TX>\n<common_properties>\n<e name=\"author\">A. N. Other</e>\n<e name=\"project\" ro=\"true\">P&#228;d</e><e name=\"empty\"/>\n</common_properties>\n</HDcomment>";
        assert_eq!(main_text(hd), "brake & test");
        assert_eq!(
            properties(hd),
            [
                ("author".to_string(), "A. N. Other".to_string()),
                ("project".into(), "Päd".into()),
                ("empty".into(), String::new())
            ]
        );
        assert_eq!(main_text("<CNcomment><TX/></CNcomment>"), "");
        assert_eq!(
            main_text("<CNunit><TXx>no</TXx><TX><![CDATA[km/h & more]]></TX></CNunit>"),
            "km/h & more"
        );
        assert_eq!(main_text("<X>a <b>bold</b> word</X>"), "a bold word");
        assert_eq!(
            element_text(
                "<FHcomment><tool_id>asammdf</tool_id></FHcomment>",
                "tool_id"
            )
            .as_deref(),
            Some("asammdf")
        );
        // Not well-formed: what can be found, no panic.
        for bad in [
            "<TX",
            "<e name=",
            "<e name=\"x\">unclosed",
            "&#xFFFFFFFFF;",
            "&",
            "<e  name='q'>v</e>",
        ] {
            let _ = (main_text(bad), properties(bad));
        }
        assert_eq!(
            properties("<e  name='q'>v</e>"),
            [("q".to_string(), "v".to_string())]
        );
    }
}
