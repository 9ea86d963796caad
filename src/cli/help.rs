//! What to do about an error, for the terminal: the core's errors say what is wrong and
//! where; the advice that names a flag of this command line is added here, as a separate
//! `help:` line, so the library never speaks of flags it does not have.

use autopen::Error;
use autopen::device::DeviceError;
use autopen::error::{BatchNext, Setting, Stop};

/// The advice for an error, if there is any to give.
pub fn help(e: &Error) -> Option<String> {
    match e {
        Error::Missing { lendable: true, .. } => Some(
            "leave them out with --missing skip, or borrow them from the built-in hands with \
             --missing fallback"
                .into(),
        ),
        Error::Missing {
            lendable: false, ..
        } => Some("leave them out with --missing skip".into()),
        Error::Unsafe { .. } => Some("plot it anyway with --force".into()),
        Error::Stopped { reason, .. } => Some(stop_help(reason).into()),
        Error::Device(d) => device_help(d).map(Into::into),
        Error::OutOfRange { what, .. } | Error::Setting { what, .. } => Some(setting_help(*what)),
        Error::DoesNotFit { place, .. } => Some(fit_help(*place).into()),
        Error::Batch { next, .. } => Some(batch_help(next)),
        Error::BatchStopped {
            source, failed_row, ..
        } => {
            let go_on = match failed_row {
                None => "`--resume` continues the batch on the same paper".to_string(),
                Some(row) => format!(
                    "go on with the other rows with --resume, and replot this one on fresh \
                     paper with --redo {row}"
                ),
            };
            Some(match help(source) {
                Some(first) => format!("{first}; {go_on}"),
                None => go_on,
            })
        }
        _ => None,
    }
}

/// The flag that sets a setting of the core.
pub fn flag(s: Setting) -> &'static str {
    match s {
        Setting::Dpi => "--dpi",
        Setting::PenWidth => "--pen-width",
        Setting::Margins => "--margins",
        Setting::Size => "--size",
        Setting::LineSpacing => "--line-spacing",
        Setting::WordSpacing => "--word-spacing",
        Setting::Sheet => "--sheet",
        Setting::MaxPages => "--max-pages",
        Setting::Envelope => "--envelope",
        _ => "the matching option",
    }
}

/// How to change a setting that is out of range or does not suit.
pub fn setting_help(s: Setting) -> String {
    match s {
        Setting::Sheet => {
            "name the sheet and page the strokes were written on with --sheet PAPER:PAGE (e.g. a4:1)"
                .into()
        }
        Setting::MaxPages => "allow more pages with --max-pages, or shorten the letter".into(),
        Setting::Margins => "give the margins as --margins M, V,H or T,R,B,L in mm".into(),
        other => format!("change it with {}", flag(other)),
    }
}

/// How to make writing fit its place.
fn fit_help(place: Setting) -> &'static str {
    match place {
        Setting::Envelope => "try a smaller --size or a larger --envelope",
        _ => "try a smaller --size or margins",
    }
}

/// How a batch can go on.
fn batch_help(next: &BatchNext) -> String {
    match next {
        BatchNext::Overwrite => {
            "choose another folder, or replace the batch with --overwrite".into()
        }
        BatchNext::WriteGcode { machine } => {
            format!("write it with `autopen batch … --gcode --machine {machine}`")
        }
        BatchNext::OtherMachine { written_for } => {
            format!("pass --machine {written_for}, or write the batch again for this machine")
        }
        BatchNext::NoSuchRow => "pass --redo rows of the batch that have G-code".into(),
        BatchNext::NothingToResume => "plot the batch without --resume".into(),
        BatchNext::Begun => "go on with --resume, replot a row with --redo ROW, or move the \
                             journal away to start over"
            .into(),
        _ => "see `autopen batch plot --help`".into(),
    }
}

/// How to go on after a job stopped.
fn stop_help(reason: &Stop) -> &'static str {
    match reason {
        Stop::OnRequest => "continue where it stopped with --resume",
        Stop::Alarm { .. } => {
            "clear the alarm (autopen home, or --unlock), then continue with --resume"
        }
        Stop::Disconnected => "reconnect the plotter and run again with --resume",
        Stop::Reset => "check the plotter, then continue on the same paper with --resume",
    }
}

/// How to go on after a device error.
fn device_help(e: &DeviceError) -> Option<&'static str> {
    match e {
        DeviceError::Garbled { .. } => {
            Some("check the cable and the baud rate (--baud), then run again with --resume")
        }
        DeviceError::Stalled { .. } => Some(
            "reset the controller (or power it off and on), then continue on the same paper \
             with --resume",
        ),
        DeviceError::Disconnected(_) => Some("reconnect the plotter and run again with --resume"),
        DeviceError::Open { .. } | DeviceError::NoPort(_) => {
            Some("list the serial ports with `autopen ports`, then pass one with --port")
        }
        DeviceError::NotAController { .. } => {
            Some("check --port names the plotter and --baud its speed")
        }
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_setting_out_of_range_is_said_in_core_terms_and_the_help_names_its_flag() {
        let e = Error::out_of_range(Setting::Dpi, 5.0, &autopen::render::RenderOptions::DPI);
        assert_eq!(
            e.to_string(),
            "PNG resolution 5: must be at least 10 and at most 2400 dpi"
        );
        assert!(!e.to_string().contains("--"), "{e}");
        assert_eq!(help(&e).as_deref(), Some("change it with --dpi"));
        for (s, f) in [
            (Setting::PenWidth, "--pen-width"),
            (Setting::Size, "--size"),
            (Setting::LineSpacing, "--line-spacing"),
            (Setting::WordSpacing, "--word-spacing"),
            (Setting::Sheet, "--sheet"),
            (Setting::MaxPages, "--max-pages"),
            (Setting::Margins, "--margins"),
        ] {
            assert!(setting_help(s).contains(f), "{s}: {}", setting_help(s));
        }
    }

    #[test]
    fn a_stopped_batch_keeps_the_sheet_s_error_and_says_how_to_go_on() {
        let e = Error::BatchStopped {
            source: Box::new(Error::Stopped {
                file: "row-1.gcode".into(),
                reason: Stop::Disconnected,
                progress: "12 of 80 lines".into(),
            }),
            sheet: "row 1".into(),
            failed_row: None,
        };
        let h = help(&e).unwrap_or_default();
        assert!(h.starts_with("reconnect the plotter"), "{h}");
        assert!(h.contains("--resume"), "{h}");
        let failed = Error::BatchStopped {
            source: Box::new(Error::Invalid("line 40 refused".into())),
            sheet: "row 3".into(),
            failed_row: Some(3),
        };
        assert!(
            failed
                .to_string()
                .ends_with("the batch stopped in row 3: row 3 failed")
        );
        assert!(help(&failed).unwrap_or_default().contains("--redo 3"));
        let fit = Error::DoesNotFit {
            message: "cannot fit".into(),
            place: Setting::Envelope,
        };
        assert_eq!(fit.setting(), Some(Setting::Size));
        assert!(help(&fit).unwrap_or_default().contains("--envelope"));
    }
}
