//! The command line's choices (`--cursive`, `--missing`, `--format`, …) as clap value enums.
//! The core crate has no clap: each enum here mirrors one of its enums variant for variant
//! (the doc comments are the help texts of the values) and converts into it.

/// Define a clap value enum that mirrors a core enum, with `From` both ways.
macro_rules! mirror {
    (
        $(#[$meta:meta])*
        $name:ident => $core:ty {
            $( $(#[$vmeta:meta])* $variant:ident ),+ $(,)?
        }
    ) => {
        $(#[$meta])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
        pub enum $name {
            $( $(#[$vmeta])* $variant ),+
        }

        impl From<$name> for $core {
            fn from(v: $name) -> Self {
                type Core = $core;
                match v {
                    $( $name::$variant => Core::$variant ),+
                }
            }
        }

        impl From<$core> for $name {
            fn from(v: $core) -> Self {
                type Core = $core;
                match v {
                    $( Core::$variant => $name::$variant ),+
                }
            }
        }
    };
}

mirror! {
    /// Whether adjacent letters are joined (`--cursive`).
    CursiveMode => autopen::synth::word::CursiveMode {
        /// Join with the writer's cursive probability for each pair.
        Auto,
        /// Never join (print every letter separately).
        Never,
        /// Join every pair of letters.
        Always,
    }
}

mirror! {
    /// What to do with characters the style cannot write (`--missing`).
    MissingPolicy => autopen::synth::page::MissingPolicy {
        /// Refuse, listing the characters.
        Error,
        /// Leave them out.
        Skip,
        /// Take them from the built-in style, at the writer's x-height.
        Fallback,
    }
}

mirror! {
    /// An input format (`--format`).
    InputFormat => autopen::ink::read::InputFormat {
        /// UNIPEN (`.SEGMENT` data files including pen data).
        Unipen,
        /// UJI Pen Characters v2.
        Ujipen,
        /// The native `autopen-ink` JSON.
        Json,
        /// W3C InkML, as tablets and note apps export it.
        Inkml,
        /// SVG strokes from a notes or drawing app (each path or polyline one pen stroke), or a
        /// page of `autopen sheet` filled in one (placed by the sheet's layout).
        Svg,
    }
}

mirror! {
    /// Which isolated sessions to learn letter forms from (`--hand`).
    HandChoice => autopen::style::train::HandChoice {
        /// Printed sessions only.
        Printed,
        /// Cursive sessions only.
        Cursive,
        /// Both, kept apart as allographs.
        Both,
    }
}

mirror! {
    /// The paper a sample sheet is laid out for (`autopen sheet --paper`).
    Paper => autopen::scan::layout::Paper {
        /// ISO A4, 210 × 297 mm.
        A4,
        /// US Letter, 8.5 × 11 in.
        Letter,
    }
}

mirror! {
    /// The envelope and card sizes (`--envelope`).
    Envelope => autopen::batch::Envelope {
        /// C6, 162 × 114 mm (an A6 card, or A4 folded in four).
        C6,
        /// C5, 229 × 162 mm (A5, or A4 folded once).
        C5,
        /// DL, 220 × 110 mm (A4 folded in three).
        Dl,
        /// US #10, 9.5 × 4.125 in (241.3 × 104.8 mm; US letter folded in three).
        Us10,
        /// A6 postcard, 148 × 105 mm (the address on the card itself).
        A6,
    }
}
