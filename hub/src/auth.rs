//! Bearer-token authentication: which member of which fleet a token is.
//!
//! The token's SHA-256 is compared against every member of every fleet,
//! always all of them and without early exit, so the time taken tells an
//! attacker nothing about how close a guess was or which fleet it hit.

use crate::config::{FleetConfig, Role, token_digest};
use fleetkb_core::ids::{FleetId, MemberId};

/// The member a request speaks for.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Caller {
    pub fleet: FleetId,
    pub member: MemberId,
    pub role: Role,
}

/// Every member's token digest, across fleets.
#[derive(Debug, Default)]
pub struct Tokens {
    entries: Vec<([u8; 32], Caller)>,
}

impl Tokens {
    /// The tokens of the configured fleets.
    pub fn new(fleets: &[FleetConfig]) -> Self {
        let entries = fleets
            .iter()
            .flat_map(|f| {
                f.members.iter().map(|m| {
                    (
                        m.token_sha256,
                        Caller {
                            fleet: f.name.clone(),
                            member: m.id.clone(),
                            role: m.role,
                        },
                    )
                })
            })
            .collect();
        Tokens { entries }
    }

    /// The member holding `token`, if any.
    pub fn lookup(&self, token: &str) -> Option<&Caller> {
        let digest = token_digest(token);
        let mut found = None;
        for (i, (candidate, _)) in self.entries.iter().enumerate() {
            if constant_time_eq(candidate, &digest) {
                found = Some(i);
            }
        }
        found.and_then(|i| self.entries.get(i)).map(|(_, c)| c)
    }
}

fn constant_time_eq(a: &[u8; 32], b: &[u8; 32]) -> bool {
    let mut diff = 0u8;
    for (x, y) in a.iter().zip(b) {
        diff |= x ^ y;
    }
    std::hint::black_box(diff) == 0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::parse_fleet;
    use std::path::Path;

    #[test]
    fn a_token_names_its_member_and_nothing_else() {
        let text = format!(
            "name = \"demo\"\n[[members]]\nid = \"r1\"\nrole = \"robot\"\ntoken_sha256 = \"{}\"\n",
            crate::config::hex(&token_digest("secret"))
        );
        let fleet = parse_fleet(Path::new("demo.toml"), &text).expect("valid");
        let tokens = Tokens::new(&[fleet]);
        let caller = tokens.lookup("secret").expect("known token");
        assert_eq!(caller.member.as_str(), "r1");
        assert_eq!(caller.role, Role::Robot);
        assert!(tokens.lookup("secreT").is_none());
        assert!(tokens.lookup("").is_none());
    }
}
