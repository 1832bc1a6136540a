//! One vocabulary across the commands: the options of every command's `--help` (the real
//! binaries, `pum-bridge` and `pum-mock`) are listed, and an option that several commands take
//! has one name and one placeholder everywhere, shows its default, and its help is short; the
//! retired spellings are gone from the help but still parse (users' scripts); `surgery` takes
//! every real-time option of `track`.

mod runtime_support;

use std::collections::{BTreeMap, BTreeSet};
use std::process::Command;

use runtime_support::{bridge_exe, mock_exe};

/// One option as a command's `--help` lists it.
#[derive(Debug, Clone)]
struct Opt {
    /// `<MM>`, `[<ADDR>]`, or empty for a flag.
    placeholder: String,
    /// Its help text, all lines joined.
    help: String,
}

fn help_of(exe: &std::path::Path, args: &[&str]) -> String {
    let out = Command::new(exe).args(args).output().expect("run --help");
    assert_eq!(out.status.code(), Some(0), "{args:?}");
    String::from_utf8(out.stdout).unwrap()
}

/// The options of a `--help` text (clap's layout: `  -x, --name <P>  help`, continuation
/// lines indented further).
fn options(help: &str) -> BTreeMap<String, Opt> {
    let mut out = BTreeMap::new();
    let mut current: Option<String> = None;
    // The options sections: `Options:` and each help heading after it (`Live run:`), each up
    // to the next heading; a heading whose first line is no option (the after-help's sections,
    // which mention options too) is no options section.
    let lines: Vec<&str> = help.lines().collect();
    let mut section = Vec::new();
    let mut i = lines
        .iter()
        .position(|l| *l == "Options:")
        .expect("an Options: heading");
    while i < lines.len() {
        let body: Vec<&str> = lines[i + 1..]
            .iter()
            .take_while(|l| l.is_empty() || l.starts_with(' '))
            .copied()
            .collect();
        let first = body.iter().find(|l| !l.trim().is_empty());
        if first.is_some_and(|l| l.trim_start().starts_with('-')) {
            section.extend(body.iter().copied());
        }
        i += 1 + body.len();
    }
    for line in section {
        let trimmed = line.trim_start();
        let option = trimmed
            .strip_prefix("--")
            .or_else(|| trimmed.get(4..).and_then(|t| t.strip_prefix("--")))
            .filter(|_| line.starts_with("  "));
        match option {
            Some(rest) => {
                let (spec, help) = rest.split_once("  ").unwrap_or((rest, ""));
                let (name, placeholder) = spec.split_once(' ').unwrap_or((spec, ""));
                out.insert(
                    name.to_owned(),
                    Opt {
                        placeholder: placeholder.trim().to_owned(),
                        help: help.trim().to_owned(),
                    },
                );
                current = Some(name.to_owned());
            }
            None if line.starts_with("      ") && !trimmed.is_empty() => {
                if let Some(o) = current.as_ref().and_then(|c| out.get_mut(c)) {
                    o.help.push(' ');
                    o.help.push_str(trimmed);
                }
            }
            None => current = None,
        }
    }
    out.remove("help");
    out.remove("version");
    out
}

/// Every command's options, by command.
fn all_options() -> BTreeMap<String, BTreeMap<String, Opt>> {
    let mut all = BTreeMap::new();
    for command in [
        "track", "surgery", "paper", "demo", "probe", "identify", "soak",
    ] {
        let help = help_of(&bridge_exe(), &[command, "--help"]);
        all.insert(format!("pum-bridge {command}"), options(&help));
    }
    all.insert(
        "pum-mock".into(),
        options(&help_of(&mock_exe(), &["--help"])),
    );
    all
}

/// The values of a placeholder that lists them (`<paper|stable|auto>`), if it does.
fn values(placeholder: &str) -> Option<BTreeSet<&str>> {
    let inner = placeholder.trim_start_matches("[<").trim_start_matches('<');
    let inner = inner.trim_end_matches(">]").trim_end_matches('>');
    inner.contains('|').then(|| inner.split('|').collect())
}

#[test]
fn every_command_lists_its_options() {
    let all = all_options();
    for (command, opts) in &all {
        println!(
            "{command}: {}",
            opts.keys().cloned().collect::<Vec<_>>().join(" ")
        );
        assert!(opts.len() >= 5, "{command}: {opts:?}");
        for (name, o) in opts {
            assert!(!o.help.is_empty(), "{command} --{name} has no help");
        }
    }
    assert!(all["pum-bridge track"].contains_key("max-consecutive-misses"));
}

#[test]
fn one_name_and_one_placeholder_per_option_across_commands() {
    let all = all_options();
    // The retired spellings: each has one name now (kept as hidden aliases).
    for retired in [
        "amplitude",
        "delay",
        "period-ms",
        "membrane-contact-mm",
        "membrane-stiffness-n-per-mm",
        "tear-force-n",
        "membrane-no-tear",
    ] {
        for (command, opts) in &all {
            assert!(
                !opts.contains_key(retired),
                "{command} shows --{retired}: the option has one name across the commands"
            );
        }
    }
    // An option in several commands: the same placeholder, or value lists one of which holds
    // the other (`paper --gains` has no `auto`).
    let mut by_name: BTreeMap<&str, Vec<(&str, &Opt)>> = BTreeMap::new();
    for (command, opts) in &all {
        for (name, o) in opts {
            by_name.entry(name).or_default().push((command, o));
        }
    }
    let mut shared = 0;
    for (name, uses) in &by_name {
        if uses.len() < 2 {
            continue;
        }
        shared += 1;
        let (first_command, first) = uses[0];
        for (command, o) in &uses[1..] {
            let agree = o.placeholder == first.placeholder
                || match (values(&o.placeholder), values(&first.placeholder)) {
                    (Some(a), Some(b)) => a.is_subset(&b) || b.is_subset(&a),
                    _ => false,
                };
            assert!(
                agree,
                "--{name}: {first_command} says {:?}, {command} says {:?}",
                first.placeholder, o.placeholder
            );
        }
    }
    assert!(shared >= 15, "only {shared} options shared");
}

#[test]
fn defaults_are_shown_and_help_is_short() {
    let all = all_options();
    let with_defaults = [
        "link",
        "gains",
        "rate",
        "pace",
        "compensate",
        "controller",
        "apply-delay",
        "amp",
        "freq",
        "duration",
        "wave",
        "max-consecutive-misses",
        "naive-baseline-s",
        "membrane-at",
        "membrane-stiffness",
        "membrane-tear",
    ];
    for (command, opts) in &all {
        for (name, o) in opts {
            if with_defaults.contains(&name.as_str()) {
                assert!(
                    o.help.contains("[default: "),
                    "{command} --{name} does not show its default: {}",
                    o.help
                );
            }
            // The long reasoning goes to the docs; the live view's connection recipe is the
            // longest help that stays.
            assert!(
                o.help.chars().count() <= 400,
                "{command} --{name}: {} characters of help",
                o.help.chars().count()
            );
        }
    }
    // One default for the same choice: `paper` runs the gains `track` runs.
    let gains = |c: &str| all[c]["gains"].help.clone();
    assert!(gains("pum-bridge paper").contains("[default: stable]"));
    assert!(gains("pum-bridge track").contains("[default: stable]"));
}

#[test]
fn surgery_takes_the_realtime_options_of_track() {
    let all = all_options();
    for name in [
        "rt-priority",
        "cpu",
        "lock-memory",
        "no-rt",
        "naive-baseline-s",
        "max-consecutive-misses",
        "rate",
        "pace",
        "force-rate",
    ] {
        assert!(all["pum-bridge track"].contains_key(name), "track --{name}");
        assert!(
            all["pum-bridge surgery"].contains_key(name),
            "surgery --{name}"
        );
    }
}

#[test]
fn the_retired_spellings_still_parse() {
    // `--help` after them: parsed (an unknown option would exit 2 first), nothing run.
    for args in [
        &["paper", "--amplitude", "1", "--delay", "1", "--help"][..],
        &[
            "surgery",
            "--procedure",
            "scripts/vta-surgery.toml",
            "--check",
            "--simulate",
            "--membrane-contact-mm",
            "10",
            "--membrane-stiffness-n-per-mm",
            "0.3",
            "--tear-force-n",
            "none",
            "--help",
        ][..],
    ] {
        help_of(&bridge_exe(), args);
    }
    help_of(
        &mock_exe(),
        &["--period-ms", "1.25", "--membrane-no-tear", "--help"],
    );
}
