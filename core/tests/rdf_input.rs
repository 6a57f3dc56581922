//! RDF input on an OWL file in real-world RDF/XML idioms and on hostile
//! input: every failure is a typed error with a position, never a panic or
//! a stack overflow. The real ontologies of the corpus are loaded by the
//! conformance suite (`testsuite/tests/rdf_ontologies.rs`).

use fleetkb_core::rdf_input::{
    InputLimits, RdfInputError, RdfSyntax, parse_triples, parse_triples_with,
};

const FIXTURES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/rdfxml");

/// A small ontology written for these tests in the RDF/XML idioms of real
/// OWL files (DOCTYPE entities, `xml:base`, `rdf:ID`, typed node elements,
/// nested blank nodes, collections, `parseType="Resource"`, datatypes,
/// languages, property attributes, `rdf:nodeID`) gives the triples an
/// independent reader gives (rdflib 7.6 counts 39). The real ontologies
/// are loaded by the conformance suite (`testsuite/tests/rdf_ontologies.rs`).
#[test]
fn an_owl_file_in_rdf_xml_loads_with_its_triple_count_and_terms() {
    let data = std::fs::read(format!("{FIXTURES}/robot_parts.owl")).expect("fixture");
    let syntax = RdfSyntax::from_path("robot_parts.owl").expect("owl is RDF/XML");
    assert_eq!(syntax, RdfSyntax::RdfXml);
    let triples = parse_triples(&data, syntax, None).expect("the fixture loads");
    assert_eq!(triples.len(), 39, "triples as rdflib reads them");
    let lines: Vec<String> = triples.iter().map(|t| format!("{t} .")).collect();
    for expected in [
        // rdf:ID against xml:base, and an entity in rdf:about.
        "<http://example.org/robot-parts#RobotPart> <http://www.w3.org/1999/02/22-rdf-syntax-ns#type> <http://www.w3.org/2002/07/owl#Class> .",
        "<http://example.org/robot-parts#Gripper> <http://www.w3.org/2000/01/rdf-schema#subClassOf> <http://example.org/robot-parts#RobotPart> .",
        // The empty rdf:about is the base itself; languages are kept.
        "<http://example.org/robot-parts> <http://www.w3.org/2000/01/rdf-schema#label> \"Pièces de robot\"@fr .",
        // A datatype named through an entity, on a typed node element.
        "<http://example.org/robot-parts#pandaHand> <http://example.org/robot-parts#maxEffort> \"70.0\"^^<http://www.w3.org/2001/XMLSchema#double> .",
        "<http://example.org/robot-parts#pandaHand> <http://www.w3.org/1999/02/22-rdf-syntax-ns#type> <http://example.org/robot-parts#Gripper> .",
        // A property attribute.
        "<http://example.org/robot-parts#maxEffort> <http://www.w3.org/2000/01/rdf-schema#comment> \"In newton metres.\" .",
    ] {
        assert!(
            lines.iter().any(|l| l == expected),
            "missing {expected}\nin {lines:#?}"
        );
    }
    // The collection of three joint classes is a three-cell rdf:List.
    let firsts = lines
        .iter()
        .filter(|l| l.contains("22-rdf-syntax-ns#first>"))
        .count();
    assert_eq!(firsts, 3);
}

/// What a hostile or broken input must give: the position (None when the
/// parser cannot know it) and a fragment of the message.
fn check(data: &[u8], syntax: RdfSyntax, position: Option<(u64, u64)>, fragment: &str) {
    let err: RdfInputError = match parse_triples(data, syntax, None) {
        Ok(t) => panic!(
            "accepted {} triples; expected an error with {fragment:?}",
            t.len()
        ),
        Err(e) => e,
    };
    assert!(
        err.message.contains(fragment),
        "message {:?} lacks {fragment:?}",
        err.message
    );
    if let Some(p) = position {
        assert_eq!(err.position, Some(p), "position of {:?}", err.message);
    } else {
        assert!(err.position.is_some(), "no position in {:?}", err.message);
    }
    assert!(
        err.message.starts_with(syntax.name()),
        "message names the syntax: {:?}",
        err.message
    );
}

fn deep_turtle(depth: usize) -> String {
    let mut s = String::from("<http://x/s> <http://x/p> ");
    for _ in 0..depth {
        s.push_str("[ <http://x/p> ");
    }
    s.push_str("1 ");
    for _ in 0..depth {
        s.push_str("] ");
    }
    s.push_str(".\n");
    s
}

fn deep_json(depth: usize) -> String {
    let mut s = String::from("{\"@id\": \"http://x/s\", \"http://x/p\": ");
    for _ in 0..depth {
        s.push_str("[{\"http://x/p\": ");
    }
    s.push('1');
    for _ in 0..depth {
        s.push_str("}]");
    }
    s.push('}');
    s
}

fn deep_xml(depth: usize) -> String {
    let mut s = String::from(
        "<?xml version=\"1.0\"?>\n<rdf:RDF xmlns:rdf=\"http://www.w3.org/1999/02/22-rdf-syntax-ns#\" xmlns:x=\"http://x/\">\n<rdf:Description rdf:about=\"http://x/s\">",
    );
    for _ in 0..depth {
        s.push_str("<x:p><rdf:Description>");
    }
    for _ in 0..depth {
        s.push_str("</rdf:Description></x:p>");
    }
    s.push_str("</rdf:Description></rdf:RDF>\n");
    s
}

#[test]
fn deep_nesting_is_refused_at_the_first_level_too_deep() {
    // 26 characters of subject and predicate, then "[ <http://x/p> " is 15.
    check(
        deep_turtle(100_000).as_bytes(),
        RdfSyntax::Turtle,
        Some((1, 27 + 64 * 15)),
        "nested deeper than the limit of 64 levels",
    );
    check(
        deep_json(100_000).as_bytes(),
        RdfSyntax::JsonLd,
        None,
        "nested deeper than the limit of 64 levels",
    );
    check(
        deep_xml(100_000).as_bytes(),
        RdfSyntax::RdfXml,
        None,
        "nested deeper than the limit of 64 levels",
    );
    // Within the limit, nesting is fine.
    for (data, syntax) in [
        (deep_turtle(30), RdfSyntax::Turtle),
        (deep_json(30), RdfSyntax::JsonLd),
        (deep_xml(30), RdfSyntax::RdfXml),
    ] {
        let triples = parse_triples(data.as_bytes(), syntax, None)
            .unwrap_or_else(|e| panic!("{syntax} within limits: {e}"));
        assert!(triples.len() >= 30, "{syntax}: {}", triples.len());
    }
}

/// The pre-scan is the guard, but the parsers themselves must not overflow
/// the stack either (this test runs on a default 2 MiB test thread).
#[test]
fn parsers_survive_deep_nesting_without_limits() {
    for (data, syntax) in [
        (deep_turtle(100_000), RdfSyntax::Turtle),
        (deep_json(100_000), RdfSyntax::JsonLd),
        (deep_xml(20_000), RdfSyntax::RdfXml),
    ] {
        let result = parse_triples_with(data.as_bytes(), syntax, None, &InputLimits::UNLIMITED);
        // Either outcome is acceptable; reaching this line is the test.
        if let Err(e) = result {
            assert!(!e.message.is_empty());
        }
    }
}

#[test]
fn huge_literals_are_refused_with_their_start() {
    let big = "a".repeat(2 << 20);
    check(
        format!("<http://x/s> <http://x/p> \"{big}\" .").as_bytes(),
        RdfSyntax::Turtle,
        Some((1, 27)),
        "a literal longer than the limit of 1048576 bytes",
    );
    check(
        format!("<http://x/s> <http://x/p> \"{big}\" .\n").as_bytes(),
        RdfSyntax::NTriples,
        Some((1, 27)),
        "longer than the limit",
    );
    check(
        format!("{{\"@id\": \"http://x/s\", \"http://x/p\": \"{big}\"}}").as_bytes(),
        RdfSyntax::JsonLd,
        Some((1, 37)),
        "longer than the limit",
    );
    check(
        format!(
            "<rdf:RDF xmlns:rdf=\"http://www.w3.org/1999/02/22-rdf-syntax-ns#\" xmlns:x=\"http://x/\">\n<rdf:Description rdf:about=\"http://x/s\"><x:p>{big}</x:p></rdf:Description></rdf:RDF>"
        )
        .as_bytes(),
        RdfSyntax::RdfXml,
        Some((2, 46)),
        "longer than the limit",
    );
    // A literal just under the limit is fine.
    let ok = "a".repeat((1 << 20) - 2);
    let t = parse_triples(
        format!("<http://x/s> <http://x/p> \"{ok}\" .").as_bytes(),
        RdfSyntax::Turtle,
        None,
    )
    .expect("under the limit");
    assert_eq!(t.len(), 1);
}

/// Issue 10.3: one limit everywhere. A literal is measured by its value
/// (no quotes, escapes decoded), so a literal of exactly the limit goes in
/// however it is written, one byte more is refused in every syntax, and the
/// error says it is the limit (not bad syntax) with what is too long.
#[test]
fn a_literal_is_measured_by_its_value_in_every_syntax() {
    let limits = InputLimits::with_max_literal_bytes(1000);
    let doc = |syntax: RdfSyntax, value: &str| match syntax {
        RdfSyntax::JsonLd => format!("{{\"@id\": \"http://x/s\", \"http://x/p\": \"{value}\"}}"),
        _ => format!("<http://x/s> <http://x/p> \"{value}\" .\n"),
    };
    for syntax in [RdfSyntax::Turtle, RdfSyntax::NTriples, RdfSyntax::JsonLd] {
        // 500 `\n` and 500 `\u0041` escapes: 4000 bytes as written, 1000
        // bytes of value.
        let escaped = format!("{}{}", "\\n".repeat(500), "\\u0041".repeat(500));
        let t = parse_triples_with(doc(syntax, &escaped).as_bytes(), syntax, None, &limits)
            .unwrap_or_else(|e| panic!("{syntax}: a 1000-byte value is within the limit: {e}"));
        assert_eq!(t.len(), 1);
        let exact = "a".repeat(1000);
        parse_triples_with(doc(syntax, &exact).as_bytes(), syntax, None, &limits)
            .unwrap_or_else(|e| panic!("{syntax}: exactly the limit: {e}"));
        let over = "a".repeat(1001);
        let e = parse_triples_with(doc(syntax, &over).as_bytes(), syntax, None, &limits)
            .expect_err("one byte over");
        let o = e
            .over_limit
            .clone()
            .unwrap_or_else(|| panic!("{syntax}: a limit error: {e}"));
        assert_eq!((o.bytes, o.limit), (Some(1001), 1000), "{syntax}");
        assert!(
            e.message.contains("longer than the limit of 1000 bytes"),
            "{e}"
        );
    }
    // Broken syntax is not a limit error.
    let e = parse_triples_with(
        b"<http://x/s> <http://x/p> .",
        RdfSyntax::Turtle,
        None,
        &limits,
    )
    .expect_err("bad Turtle");
    assert_eq!(e.over_limit, None);
}

#[test]
fn billion_laughs_is_refused_before_expansion() {
    let mut doc =
        String::from("<?xml version=\"1.0\"?>\n<!DOCTYPE rdf:RDF [\n<!ENTITY lol \"lol\">\n");
    let mut prev = "lol".to_string();
    for n in 1..=9 {
        let name = format!("lol{n}");
        doc.push_str(&format!(
            "<!ENTITY {name} \"{}\">\n",
            format!("&{prev};").repeat(10)
        ));
        prev = name;
    }
    doc.push_str("]>\n<rdf:RDF xmlns:rdf=\"http://www.w3.org/1999/02/22-rdf-syntax-ns#\" xmlns:x=\"http://x/\"><rdf:Description rdf:about=\"http://x/s\"><x:p>&lol9;</x:p></rdf:Description></rdf:RDF>");
    // lol6 is the first to pass 1 MiB (3 * 10^6 bytes); its declaration is line 9.
    check(
        doc.as_bytes(),
        RdfSyntax::RdfXml,
        Some((9, 1)),
        "entity &lol6; expands to more than the limit",
    );
    // Many references to a modest entity add up as well.
    let mut doc = String::from("<!DOCTYPE rdf:RDF [ <!ENTITY k \"");
    doc.push_str(&"k".repeat(1000));
    doc.push_str("\"> ]>\n<rdf:RDF xmlns:rdf=\"http://www.w3.org/1999/02/22-rdf-syntax-ns#\" xmlns:x=\"http://x/\"><rdf:Description rdf:about=\"http://x/s\"><x:p>");
    doc.push_str(&"&k;".repeat(2000));
    doc.push_str("</x:p></rdf:Description></rdf:RDF>");
    check(
        doc.as_bytes(),
        RdfSyntax::RdfXml,
        None,
        "a text longer than the limit",
    );
}

#[test]
fn garbage_truncation_and_wrong_syntax_are_typed_errors_with_positions() {
    let garbage: Vec<u8> = (0u32..4096)
        .map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8)
        .collect();
    for syntax in [
        RdfSyntax::Turtle,
        RdfSyntax::NTriples,
        RdfSyntax::RdfXml,
        RdfSyntax::JsonLd,
    ] {
        let err = parse_triples(&garbage, syntax, None).expect_err("garbage is not RDF");
        assert!(err.message.starts_with(syntax.name()), "{err}");
    }
    // Truncated documents of every syntax.
    check(
        b"@prefix x: <http://x/> .\nx:s x:p \"unterminated",
        RdfSyntax::Turtle,
        Some((2, 9)),
        "",
    );
    check(
        b"<http://x/s> <http://x/p> <http://x/o>",
        RdfSyntax::NTriples,
        None,
        "",
    );
    check(
        b"{\"@id\": \"http://x/s\", \"http://x/p\": [1, ",
        RdfSyntax::JsonLd,
        None,
        "",
    );
    check(
        b"<rdf:RDF xmlns:rdf=\"http://www.w3.org/1999/02/22-rdf-syntax-ns#\">\n<rdf:Description rdf:about=\"http://x/s\">",
        RdfSyntax::RdfXml,
        Some((2, 41)),
        "ends inside 2 unclosed elements",
    );
    // RDF/XML read as Turtle and Turtle read as RDF/XML say what they look like.
    let owl = std::fs::read(format!("{FIXTURES}/robot_parts.owl")).expect("robot_parts.owl");
    check(
        &owl,
        RdfSyntax::Turtle,
        None,
        "looks like RDF/XML, not Turtle",
    );
    check(
        b"@prefix x: <http://x/> .\nx:s x:p x:o .\n",
        RdfSyntax::RdfXml,
        None,
        "looks like Turtle, not RDF/XML",
    );
    check(
        b"@prefix x: <http://x/> .\nx:s x:p x:o .\n",
        RdfSyntax::JsonLd,
        Some((1, 1)),
        "looks like Turtle, not JSON-LD",
    );
}

#[test]
fn named_graphs_are_refused_and_good_input_parses() {
    let t = parse_triples(
        b"@prefix x: <http://x/> . x:s x:p [ x:q ( 1 2 ) ] .",
        RdfSyntax::Turtle,
        None,
    )
    .expect("valid");
    assert_eq!(t.len(), 2 + 4);
    let err = parse_triples(
        b"[{\"@id\": \"http://x/g\", \"@graph\": [{\"@id\": \"http://x/s\", \"http://x/p\": 1}]}]",
        RdfSyntax::JsonLd,
        None,
    )
    .expect_err("named graph");
    assert!(err.message.contains("named graph"), "{err}");
}
