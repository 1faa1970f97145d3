//! XML access for the loader: the roxmltree view of the file (line numbers for error messages,
//! what urdf-rs does not keep) and the checked reading of an extension element's attributes.

use crate::error::{Error, Result};

/// The roxmltree view of the file: line numbers for error messages and what urdf-rs does not
/// keep (whether an element is present at all).
pub(super) struct Xml<'a, 'input> {
    pub(super) doc: &'a roxmltree::Document<'input>,
    pub(super) source: &'a str,
}

impl Xml<'_, '_> {
    pub(super) fn line(&self, n: roxmltree::Node) -> u32 {
        self.doc.text_pos_at(n.range().start).row
    }

    /// The top-level `<kind name="name">` element (`kind` = "link" or "joint"), if any.
    pub(super) fn named(&self, kind: &str, name: &str) -> Option<roxmltree::Node<'_, '_>> {
        self.doc.root_element().children().find(|n| {
            n.is_element()
                && n.tag_name().name() == kind
                && n.tag_name().namespace().is_none()
                && n.attribute("name") == Some(name)
        })
    }

    /// The element path `kind name="name">sub>…` for error messages, with the line of the
    /// deepest element that exists: `joint name="flex"><axis (line 50)`.
    pub(super) fn el(&self, kind: &str, name: &str, path: &[&str]) -> String {
        let mut s = format!("{kind} name=\"{name}\"");
        for p in path {
            s.push_str("><");
            s.push_str(p);
        }
        let mut node = self.named(kind, name);
        for p in path {
            node = node.and_then(|n| {
                n.children()
                    .find(|c| c.is_element() && c.tag_name().name() == *p)
                    .or(Some(n))
            });
        }
        match node {
            Some(n) => format!("{s} (line {})", self.line(n)),
            None => s,
        }
    }

    pub(super) fn has_child(&self, kind: &str, name: &str, child: &str) -> bool {
        self.named(kind, name).is_some_and(|n| {
            n.children()
                .any(|c| c.is_element() && c.tag_name().name() == child)
        })
    }

    pub(super) fn err(&self, element: &str, message: impl Into<String>) -> Error {
        Error::urdf(self.source, element, message)
    }
}

/// Reads the attributes of one extension element, with its name and line in every error.
pub(super) struct Attrs<'a, 'b, 'input> {
    pub(super) xml: &'a Xml<'a, 'input>,
    pub(super) node: roxmltree::Node<'b, 'input>,
}

impl Attrs<'_, '_, '_> {
    fn tag(&self) -> String {
        format!("flexarm:{}", self.node.tag_name().name())
    }

    pub(super) fn el(&self, attr: &str) -> String {
        format!("{} {attr}= (line {})", self.tag(), self.xml.line(self.node))
    }

    pub(super) fn check_known(&self, known: &[&str]) -> Result<()> {
        for a in self.node.attributes() {
            if a.namespace().is_none() && !known.contains(&a.name()) {
                return Err(self.xml.err(
                    &self.el(a.name()),
                    format!(
                        "unknown attribute '{}': <{}> takes {} (see urdf/README.md)",
                        a.name(),
                        self.tag(),
                        known.join(", ")
                    ),
                ));
            }
        }
        Ok(())
    }

    pub(super) fn string(&self, attr: &str, what: &str) -> Result<String> {
        self.node
            .attribute(attr)
            .map(str::to_string)
            .ok_or_else(|| {
                self.xml.err(
                    &format!("{} (line {})", self.tag(), self.xml.line(self.node)),
                    format!("missing attribute {attr}: {what}"),
                )
            })
    }

    /// A number attribute that must be present, finite and satisfy `ok` (described by `rule`).
    pub(super) fn num(
        &self,
        attr: &str,
        unit: &str,
        ok: fn(f64) -> bool,
        rule: &str,
    ) -> Result<f64> {
        let raw = self.node.attribute(attr).ok_or_else(|| {
            self.xml.err(
                &self.el(attr),
                format!("missing attribute: add {attr}=\"…\" in {unit}, {rule}"),
            )
        })?;
        let v: f64 = raw.trim().parse().map_err(|_| {
            self.xml.err(
                &self.el(attr),
                format!("'{raw}' is not a number ({unit}, {rule})"),
            )
        })?;
        if !(v.is_finite() && ok(v)) {
            return Err(self
                .xml
                .err(&self.el(attr), format!("{v} {unit}: must be {rule}")));
        }
        Ok(v)
    }

    /// [`Attrs::num`] for an optional attribute.
    pub(super) fn opt_num(
        &self,
        attr: &str,
        unit: &str,
        ok: fn(f64) -> bool,
        rule: &str,
    ) -> Result<Option<f64>> {
        match self.node.attribute(attr) {
            None => Ok(None),
            Some(_) => self.num(attr, unit, ok, rule).map(Some),
        }
    }
}
