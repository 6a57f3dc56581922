//! One hub per data folder (issue 10.6): a second hub on the same `--data`
//! is refused with an error naming the running one, and starts once the
//! first has stopped.

mod common;

use common::*;
use fleetkb_hub::fleet::FleetOptions;
use fleetkb_hub::http::Hub;

#[test]
fn a_second_hub_on_one_data_folder_is_refused_naming_the_holder() {
    let t = TestHub::new(1);
    let configs = fleetkb_hub::config::load_fleets(&t.dir.path().join("fleets")).expect("configs");
    let err = Hub::open(
        configs.clone(),
        &t.dir.path().join("data"),
        64 * 1024,
        FleetOptions::default(),
    )
    .expect_err("a second hub is refused");
    let text = err.to_string();
    assert!(text.contains("in use by another hub"), "{text}");
    assert!(
        text.contains(&format!("pid {}", std::process::id())),
        "{text}"
    );
    let head = t.head();
    let t = t.restart();
    assert_eq!(t.head(), head, "the first hub's data is untouched");
}
