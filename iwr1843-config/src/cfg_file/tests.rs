//! Parser tests: fixtures, bad input, and the round-trip property.

use proptest::prelude::*;

use super::*;
use crate::Num;
use crate::testutil::{FIXTURES, fixture_text};

#[test]
fn every_fixture_parses_and_prints_back_byte_for_byte() {
    for name in FIXTURES {
        let text = fixture_text(name);
        let cfg = CfgFile::parse(&text).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(cfg.to_string(), text, "{name}");
        assert!(cfg.commands().count() > 20, "{name}");
    }
}

#[test]
fn keeps_comments_blank_lines_crlf_and_odd_spacing() {
    let text =
        "% header\r\n\r\n  sensorStop\r\nframeCfg  0 2\t182 0 100 1 0  \r\ncfarFovCfg -1 1 -1 1.00";
    let cfg = CfgFile::parse(text).unwrap();
    assert_eq!(cfg.to_string(), text);
    assert!(matches!(&cfg.lines[0].content, LineContent::Comment(c) if c == "% header"));
    assert!(matches!(&cfg.lines[1].content, LineContent::Blank(_)));
    let cmds: Vec<_> = cfg.commands().map(|c| (c.line_no, c.value.to_string())).collect();
    assert_eq!(cmds[1], (4, "frameCfg 0 2 182 0 100 1 0".to_owned()));
    assert_eq!(cmds[2].1, "cfarFovCfg -1 1 -1 1.00");
}

#[test]
fn edited_command_prints_canonically_instead_of_its_stale_raw_text() {
    let mut cfg = CfgFile::parse("frameCfg  0 2 182 0 100 1 0\n").unwrap();
    let LineContent::Command(CliCommand::FrameCfg(f)) = &mut cfg.lines[0].content else { panic!() };
    f.num_loops = Num::new(64);
    assert_eq!(cfg.to_string(), "frameCfg 0 2 64 0 100 1 0\n");
}

#[test]
fn errors_carry_the_line_number() {
    let err = CfgFile::parse("% ok\nsensorStop\nchannelCfg 15 7\n").unwrap_err();
    assert_eq!(err.line_no(), Some(3));
    assert!(err.to_string().starts_with("line 3: `channelCfg` takes 3 arguments"), "{err}");
}

#[test]
fn rejects_empty_and_comment_only_files() {
    assert_eq!(CfgFile::parse(""), Err(ParseError::Empty));
    assert_eq!(CfgFile::parse("% only a comment\n\n"), Err(ParseError::Empty));
}

#[test]
fn rejects_a_line_of_ten_thousand_and_one_characters() {
    let text = format!("sensorStop\n% {}\n", "x".repeat(MAX_LINE_CHARS));
    let err = CfgFile::parse(&text).unwrap_err();
    assert_eq!(
        err,
        ParseError::LineTooLong {
            line_no: 2,
            len_chars: MAX_LINE_CHARS + 2,
            max_chars: MAX_LINE_CHARS
        }
    );
}

#[test]
fn long_unknown_word_is_shortened_in_the_error() {
    let err = CfgFile::parse(&"y".repeat(5000)).unwrap_err();
    assert!(err.to_string().len() < 100, "{err}");
}

#[test]
fn rejects_binary_and_non_utf8_bytes() {
    let err = CfgFile::parse_bytes(b"sensorStop\n\x00\x01\x02ELF").unwrap_err();
    assert_eq!(err, ParseError::Binary { line_no: 2, byte: 0 });
    let err = CfgFile::parse_bytes(b"sensorStop\nflushCfg\n\xff\xfe").unwrap_err();
    assert_eq!(err, ParseError::NotUtf8 { line_no: 3 });
    assert!(CfgFile::parse_bytes(b"sensorStop\r\n").is_ok());
}

/// Random tokens of the right kind for each argument of a fixed-arity command.
fn command_line() -> impl Strategy<Value = String> {
    let names: Vec<&'static str> =
        CliCommand::names().filter(|n| CliCommand::args_of(n).is_some()).collect();
    proptest::sample::select(names).prop_flat_map(|name| {
        let args = CliCommand::args_of(name).unwrap_or_default();
        let tokens: Vec<BoxedStrategy<String>> =
            args.iter().map(|(_, kind)| token(*kind)).collect();
        tokens.prop_map(move |t| {
            std::iter::once(name.to_owned()).chain(t).collect::<Vec<_>>().join(" ")
        })
    })
}

fn token(kind: ArgKind) -> BoxedStrategy<String> {
    match kind {
        ArgKind::Int { min, max } => prop_oneof![
            (min..=max).prop_map(|v| v.to_string()),
            (0..=max.min(0xffff)).prop_map(|v| format!("0x{v:X}")),
        ]
        .boxed(),
        ArgKind::Float => prop_oneof![
            (-1e6f64..1e6).prop_map(|v| v.to_string()),
            (-1000i32..1000, 0usize..4).prop_map(|(v, d)| format!("{:.d$}", f64::from(v) / 7.0)),
        ]
        .boxed(),
    }
}

fn cfg_text() -> impl Strategy<Value = String> {
    let line = prop_oneof![
        4 => command_line(),
        1 => "% [ -~]{0,30}",
        1 => "[ \t]{0,3}",
        1 => Just("sensorStart 0".to_owned()),
        1 => proptest::collection::vec(-9i32..9, 25).prop_map(|v| {
            let nums: Vec<String> = v.iter().map(i32::to_string).collect();
            format!("compRangeBiasAndRxChanPhase {}", nums.join(" "))
        }),
    ];
    (command_line(), proptest::collection::vec(line, 0..20), any::<bool>()).prop_map(
        |(first, rest, newline)| {
            let body = std::iter::once(first).chain(rest).collect::<Vec<_>>().join("\n");
            if newline { body + "\n" } else { body }
        },
    )
}

proptest! {
    #[test]
    fn parse_of_display_is_identity(text in cfg_text()) {
        let cfg = CfgFile::parse(&text).unwrap();
        let shown = cfg.to_string();
        prop_assert_eq!(&shown, &text);
        prop_assert_eq!(CfgFile::parse(&shown).unwrap(), cfg);
    }

    #[test]
    fn single_command_display_round_trips(line in command_line()) {
        let cmd: CliCommand = line.parse().unwrap();
        prop_assert_eq!(cmd.to_string(), line.clone());
        prop_assert_eq!(cmd.to_string().parse::<CliCommand>().unwrap(), cmd);
    }

    #[test]
    fn arbitrary_bytes_never_panic_the_parser(bytes in proptest::collection::vec(any::<u8>(), 0..200)) {
        let _ = CfgFile::parse_bytes(&bytes);
    }
}
