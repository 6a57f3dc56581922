//! Interning of RDF terms into dense `u32` ids, so that the fact indexes
//! hash and compare integers instead of strings.
//!
//! Ids are never reused or freed while a [`super::Kb`] is open: a fact that
//! expires leaves its terms interned. That keeps every id valid for the
//! life of the base (no dangling ids in indexes or subscriptions) at the
//! cost of memory for terms that are seen once; reopening the base drops them.

use fleetkb_core::vocab::{owl, rdf, rdfs};
use oxigraph::model::{NamedNode, NamedNodeRef, NamedOrBlankNodeRef, QuadRef, Term, TermRef};
use std::collections::HashMap;

/// A term's id in the [`Interner`].
pub(crate) type Id = u32;

/// A fact as three term ids: subject, predicate, object.
pub(crate) type Fact = [Id; 3];

/// Two-way map between terms and ids.
#[derive(Debug, Default)]
pub(crate) struct Interner {
    ids: HashMap<Term, Id>,
    terms: Vec<Term>,
}

impl Interner {
    /// The id of a term, interning it on first sight.
    pub(crate) fn intern(&mut self, term: &Term) -> Id {
        if let Some(id) = self.ids.get(term) {
            return *id;
        }
        let id = Id::try_from(self.terms.len()).expect("fewer than 4 billion distinct terms");
        self.terms.push(term.clone());
        self.ids.insert(term.clone(), id);
        id
    }

    /// The id of an IRI, interning it on first sight.
    pub(crate) fn intern_iri(&mut self, iri: &str) -> Id {
        self.intern(&Term::NamedNode(NamedNode::new_unchecked(iri)))
    }

    /// The id of a term already interned.
    pub(crate) fn get(&self, term: &Term) -> Option<Id> {
        self.ids.get(term).copied()
    }

    /// The term of an id this interner handed out.
    pub(crate) fn term(&self, id: Id) -> &Term {
        &self.terms[id as usize]
    }

    /// The quad of a fact in a graph; `None` when the fact cannot be
    /// written as RDF (a literal subject or a non-IRI predicate).
    pub(crate) fn quad<'a>(&'a self, f: Fact, graph: NamedNodeRef<'a>) -> Option<QuadRef<'a>> {
        let subject = match self.term(f[0]).as_ref() {
            TermRef::NamedNode(n) => NamedOrBlankNodeRef::NamedNode(n),
            TermRef::BlankNode(b) => NamedOrBlankNodeRef::BlankNode(b),
            _ => return None,
        };
        let TermRef::NamedNode(predicate) = self.term(f[1]).as_ref() else {
            return None;
        };
        Some(QuadRef::new(
            subject,
            predicate,
            self.term(f[2]).as_ref(),
            graph,
        ))
    }

    /// The fact as an oxrdf triple, when it can be written as RDF.
    pub(crate) fn triple(&self, f: Fact) -> Option<oxigraph::model::Triple> {
        let q = self.quad(f, NamedNodeRef::new_unchecked("urn:x"))?;
        Some(oxigraph::model::Triple::new(
            q.subject.into_owned(),
            q.predicate.into_owned(),
            q.object.into_owned(),
        ))
    }

    /// Interns the three terms of a triple.
    pub(crate) fn fact_of(&mut self, t: &oxigraph::model::Triple) -> Fact {
        let s: Term = t.subject.clone().into();
        let p: Term = t.predicate.clone().into();
        [self.intern(&s), self.intern(&p), self.intern(&t.object)]
    }
}

/// Ids of the vocabulary the categorization and consistency checks use.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Vocab {
    pub(crate) type_: Id,
    pub(crate) sub_class_of: Id,
    pub(crate) sub_property_of: Id,
    pub(crate) domain: Id,
    pub(crate) range: Id,
    pub(crate) symmetric: Id,
    pub(crate) transitive: Id,
    pub(crate) functional: Id,
    pub(crate) disjoint_with: Id,
    pub(crate) nothing: Id,
    pub(crate) label: Id,
    pub(crate) rdfs_class: Id,
    pub(crate) owl_class: Id,
    pub(crate) rdf_property: Id,
    pub(crate) object_property: Id,
    pub(crate) datatype_property: Id,
}

impl Vocab {
    /// Interns the vocabulary; call once per interner.
    pub(crate) fn new(i: &mut Interner) -> Self {
        Self {
            type_: i.intern_iri(rdf::TYPE),
            sub_class_of: i.intern_iri(rdfs::SUB_CLASS_OF),
            sub_property_of: i.intern_iri(rdfs::SUB_PROPERTY_OF),
            domain: i.intern_iri(rdfs::DOMAIN),
            range: i.intern_iri(rdfs::RANGE),
            symmetric: i.intern_iri(owl::SYMMETRIC_PROPERTY),
            transitive: i.intern_iri(owl::TRANSITIVE_PROPERTY),
            functional: i.intern_iri(owl::FUNCTIONAL_PROPERTY),
            disjoint_with: i.intern_iri("http://www.w3.org/2002/07/owl#disjointWith"),
            nothing: i.intern_iri("http://www.w3.org/2002/07/owl#Nothing"),
            label: i.intern_iri(rdfs::LABEL),
            rdfs_class: i.intern_iri(rdfs::CLASS),
            owl_class: i.intern_iri(owl::CLASS),
            rdf_property: i.intern_iri("http://www.w3.org/1999/02/22-rdf-syntax-ns#Property"),
            object_property: i.intern_iri(owl::OBJECT_PROPERTY),
            datatype_property: i.intern_iri(owl::DATATYPE_PROPERTY),
        }
    }
}
