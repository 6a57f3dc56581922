use fleetkb_core::canonical::CanonicalGraph;
use fleetkb_core::ids::ItemKind;
use fleetkb_core::merge::{merge_item, MergeRules};
use std::time::Instant;
fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    let t = Instant::now();
    let base_t = std::fs::read_to_string(&a[0]).unwrap();
    let ours_t = std::fs::read_to_string(&a[1]).unwrap();
    let theirs_t = std::fs::read_to_string(&a[2]).unwrap();
    println!("read {:?}", t.elapsed());
    let t = Instant::now();
    let base = CanonicalGraph::parse_ntriples(&base_t, "x").unwrap();
    println!("parse base {:?}", t.elapsed());
    let t = Instant::now();
    let ours = CanonicalGraph::parse_ntriples_against(&ours_t, "x", &base).unwrap();
    let theirs = CanonicalGraph::parse_ntriples_against(&theirs_t, "x", &base).unwrap();
    println!("parse sides {:?}", t.elapsed());
    let rules = MergeRules::bundled();
    let t = Instant::now();
    let r = merge_item(None, Some(&base), Some(&ours), Some(&theirs), &rules);
    println!("merge no kind {:?}", t.elapsed());
    let t = Instant::now();
    let r2 = merge_item(Some(ItemKind::Objects), Some(&base), Some(&ours), Some(&theirs), &rules);
    println!("merge with validation {:?}", t.elapsed());
    let t = Instant::now();
    if let fleetkb_core::merge::ItemMerge::Clean(Some(g)) = &r2 { let s = g.to_ntriples(); std::fs::write("/tmp/o.nt", s).unwrap(); }
    println!("write {:?} {}", t.elapsed(), matches!(r, fleetkb_core::merge::ItemMerge::Clean(_)));
}
