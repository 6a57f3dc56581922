//! Scene 5: the query an operator runs over the whole fleet: which robot
//! contributed what, from the items' own provenance (`prov:wasAttributedTo`
//! on what robots learned, `kb:performedBy` on experiences).

use super::super::Narrator;
use super::super::narrate::local;
use super::super::stage::Stage;
use super::{PREFIXES, get};

/// Which robot contributed which item, over every item graph on main.
pub const WHO_LEARNED_WHAT: &str = "SELECT DISTINCT ?robot ?item WHERE {
  GRAPH ?item {
    { ?thing prov:wasAttributedTo ?robot } UNION { ?thing a kb:Situation ; kb:performedBy ?robot }
  }
} ORDER BY ?robot ?item";

pub fn play(stage: &mut Stage, n: &mut Narrator) -> anyhow::Result<()> {
    n.scene(
        5,
        "the operator asks the fleet who learned what",
        "the hub's SPARQL 1.1 over every item graph, any client",
    )?;
    let operator = stage.client("operator")?;
    let query = format!("{PREFIXES}{WHO_LEARNED_WHAT}");
    n.say("operator", "POST /fleets/demo/sparql:")?;
    for l in WHO_LEARNED_WHAT.lines() {
        n.say("", format!("  {l}"))?;
    }
    let rows = operator.select(&query)?;
    let base = "https://kb.example.org/demo/";
    let mut pairs: Vec<(String, String)> = rows
        .iter()
        .map(|r| {
            (
                local(get(r, "robot")).to_owned(),
                get(r, "item").trim_start_matches(base).to_owned(),
            )
        })
        .collect();
    pairs.dedup();
    let mut last = String::new();
    for (robot, item) in &pairs {
        let who = if *robot == last { "" } else { robot.as_str() };
        n.say("hub", format!("{who:<9}{item}"))?;
        last.clone_from(robot);
    }
    let expected = [
        ("icub-1", "plans/uncover-the-toy"),
        ("panda-1", "actions/put"),
        ("panda-1", "experiences/panda-1-take-1"),
        ("tiago-1", "actions/take"),
        ("tiago-1", "experiences/tiago-1-take-1"),
        ("tiago-1", "experiences/tiago-1-take-2"),
        ("tiago-1", "objects/toy"),
        ("tiago-1", "plans/uncover-the-toy"),
    ];
    let got: Vec<(&str, &str)> = pairs
        .iter()
        .map(|(r, i)| (r.as_str(), i.as_str()))
        .collect();
    n.check(
        got == expected,
        "every robot's contributions are on main, the plan credited to icub-1 and tiago-1",
    )?;
    let info = operator.select(&format!(
        "{PREFIXES}SELECT (COUNT(DISTINCT ?g) AS ?graphs) WHERE {{ GRAPH ?g {{ ?s ?p ?o }} }}"
    ))?;
    n.say(
        "operator",
        format!(
            "the hub holds {} named graphs (items, the inferred graph, icub-1's live graph)",
            info.first().map_or("?", |r| get(r, "graphs"))
        ),
    )?;
    Ok(())
}
