//! Fuzzes the two TOML readers with their validation: the configuration
//! (`Config::from_toml_str`, which runs `Config::validate`) and scenarios
//! (`Scenario::from_toml_str`, which builds the scene and so checks every object).
//!
//! Input: TOML text, given to both (coverage tells the fuzzer which parser it is feeding).
//! Properties: a scenario error names the file; what either parser accepts, written by the
//! library (`to_documented_toml`, `to_toml`), is accepted again and reads back equal.
#![no_main]

use libfuzzer_sys::fuzz_target;
use lidartrack::config::Config;
use lidartrack::sim::scenario::Scenario;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(cfg) = Config::from_toml_str(text) {
        let written = cfg
            .to_documented_toml()
            .expect("a valid configuration prints");
        let back = Config::from_toml_str(&written)
            .unwrap_or_else(|e| panic!("own output refused: {e}\n{written}"));
        // Compared as TOML: a NaN-free valid configuration compares equal, and the text
        // comparison also covers fields whose PartialEq would hide a difference.
        assert_eq!(
            back.to_documented_toml().expect("prints"),
            written,
            "configuration changed on the way back"
        );
    }
    match Scenario::from_toml_str(text, "fuzz.toml") {
        Ok(s) => {
            let written = s.to_toml().expect("a valid scenario prints");
            let back = Scenario::from_toml_str(&written, "written.toml")
                .unwrap_or_else(|e| panic!("own output refused: {e}\n{written}"));
            assert_eq!(
                back.to_toml().expect("prints"),
                written,
                "scenario changed on the way back"
            );
        }
        Err(e) => {
            let msg = e.to_string();
            assert!(msg.starts_with("fuzz.toml"), "{msg}");
        }
    }
});
