//! Input colour spaces: the named spaces a pipeline uses, where a frame's
//! space came from, and the conversion of its RGB into the working space
//! (linear Rec.709 primaries, D65 white) with chromatic adaptation from the
//! input's white to the display's (docs/science.md §9).

use super::{invert3, mul3, mul3v, Chromaticities, Mat3};
use serde::{Deserialize, Serialize};

/// A named input colour space (`--input-space`), with the names of
/// OpenColorIO's ACES configs as aliases.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum InputSpace {
    /// Linear Rec.709 / sRGB primaries, D65 (OpenEXR's default).
    Rec709,
    /// ACEScg: AP1 primaries, the ACES white (≈ D60).
    Acescg,
    /// ACES2065-1: AP0 primaries, the ACES white.
    #[serde(rename = "aces2065-1")]
    Aces2065_1,
    /// Linear Rec.2020 primaries, D65.
    Rec2020,
    /// Linear P3 primaries, D65.
    P3D65,
    /// CIE XYZ with an equal-energy white (OpenEXR's `XYZ` convention,
    /// OCIO's `Linear CIE-XYZ E`).
    Xyz,
}

impl InputSpace {
    /// Every named space, in the order `--help` lists them.
    pub const ALL: [InputSpace; 6] = [
        InputSpace::Rec709,
        InputSpace::Acescg,
        InputSpace::Aces2065_1,
        InputSpace::Rec2020,
        InputSpace::P3D65,
        InputSpace::Xyz,
    ];

    /// The name `--input-space` takes and the report writes.
    pub fn name(self) -> &'static str {
        match self {
            InputSpace::Rec709 => "rec709",
            InputSpace::Acescg => "acescg",
            InputSpace::Aces2065_1 => "aces2065-1",
            InputSpace::Rec2020 => "rec2020",
            InputSpace::P3D65 => "p3-d65",
            InputSpace::Xyz => "xyz",
        }
    }

    /// The OpenColorIO ACES config names and aliases that mean this space.
    fn aliases(self) -> &'static [&'static str] {
        match self {
            InputSpace::Rec709 => &[
                "Linear Rec.709 (sRGB)",
                "lin_rec709_srgb",
                "lin_rec709",
                "lin_srgb",
                "Utility - Linear - Rec.709",
                "Utility - Linear - sRGB",
                "srgb-linear",
            ],
            InputSpace::Acescg => &["ACEScg", "ACES - ACEScg", "lin_ap1", "lin_ap1_scene", "ap1"],
            InputSpace::Aces2065_1 => {
                &["ACES2065-1", "aces2065_1", "aces", "ACES - ACES2065-1", "lin_ap0", "lin_ap0_scene", "ap0"]
            }
            InputSpace::Rec2020 => &["Linear Rec.2020", "lin_rec2020", "Utility - Linear - Rec.2020"],
            InputSpace::P3D65 => &[
                "Linear P3-D65",
                "lin_p3d65",
                "Utility - Linear - P3-D65",
                "lin_displayp3",
                "Linear Display P3",
            ],
            InputSpace::Xyz => &["Linear CIE-XYZ E", "lin_ciexyze", "CIE-XYZ E", "ciexyz"],
        }
    }

    /// The space a name means: ours, or an OCIO name or alias, compared
    /// without case, spaces or punctuation (`ACES2065-1` = `aces2065_1`).
    pub fn parse(name: &str) -> Option<InputSpace> {
        let key = |s: &str| {
            s.chars().filter(|c| c.is_alphanumeric()).flat_map(char::to_lowercase).collect::<String>()
        };
        let want = key(name);
        Self::ALL.into_iter().find(|s| key(s.name()) == want || s.aliases().iter().any(|a| key(a) == want))
    }

    /// The space's primaries and white, CIE xy.
    pub fn chromaticities(self) -> Chromaticities {
        const ACES_WHITE: [f64; 2] = [0.32168, 0.33767];
        match self {
            InputSpace::Rec709 => Chromaticities::REC709,
            InputSpace::Acescg => Chromaticities {
                red: [0.713, 0.293],
                green: [0.165, 0.830],
                blue: [0.128, 0.044],
                white: ACES_WHITE,
            },
            InputSpace::Aces2065_1 => Chromaticities {
                red: [0.7347, 0.2653],
                green: [0.0, 1.0],
                blue: [0.0001, -0.0770],
                white: ACES_WHITE,
            },
            InputSpace::Rec2020 => Chromaticities::REC2020,
            InputSpace::P3D65 => Chromaticities::P3_D65,
            InputSpace::Xyz => Chromaticities {
                red: [1.0, 0.0],
                green: [0.0, 1.0],
                blue: [0.0, 0.0],
                white: [1.0 / 3.0, 1.0 / 3.0],
            },
        }
    }

    /// The named space these chromaticities are (within 1e-4), if any.
    pub fn of(c: &Chromaticities) -> Option<InputSpace> {
        Self::ALL.into_iter().find(|s| s.chromaticities().approx_eq(c))
    }
}

impl std::fmt::Display for InputSpace {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for InputSpace {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        InputSpace::parse(s).ok_or_else(|| {
            let names: Vec<&str> = Self::ALL.iter().map(|s| s.name()).collect();
            format!(
                "unknown colour space {s:?}; known: {} (or an OpenColorIO ACES config name)",
                names.join(", ")
            )
        })
    }
}

/// The chromatic adaptation from the input's white to the display's
/// (`--white-balance`).
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum WhiteBalance {
    /// Von Kries scaling in the Bradford cone space (Lam 1985; as ICC and
    /// `colour-science`): the observer adapted to the scene's white.
    #[default]
    Bradford,
    /// Von Kries scaling in CIECAM02's CAT02 space (CIE 159:2004).
    Cat02,
    /// No adaptation: the light as it is, so a D60 or equal-energy white
    /// shows tinted on a D65 display.
    None,
}

impl WhiteBalance {
    /// The cone-response matrix of the transform, `None` for no adaptation.
    fn cone_matrix(self) -> Option<Mat3> {
        match self {
            WhiteBalance::Bradford => {
                Some([[0.8951, 0.2664, -0.1614], [-0.7502, 1.7135, 0.0367], [0.0389, -0.0685, 1.0296]])
            }
            WhiteBalance::Cat02 => {
                Some([[0.7328, 0.4296, -0.1624], [-0.7036, 1.6975, 0.0061], [0.0030, 0.0136, 0.9834]])
            }
            WhiteBalance::None => None,
        }
    }

    /// The XYZ → XYZ matrix adapting a colour seen under white `from` to
    /// the colour that looks the same under white `to` (both CIE xy).
    /// Identity for no adaptation, or when the whites are the same.
    pub fn matrix(self, from: [f64; 2], to: [f64; 2]) -> Mat3 {
        const I: Mat3 = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        let Some(m) = self.cone_matrix() else { return I };
        if (from[0] - to[0]).abs() < 1e-6 && (from[1] - to[1]).abs() < 1e-6 {
            return I;
        }
        let m_inv = invert3(&m).expect("cone matrices are invertible");
        let (src, dst) = (mul3v(&m, &super::xyz_of(from)), mul3v(&m, &super::xyz_of(to)));
        let d = [[dst[0] / src[0], 0.0, 0.0], [0.0, dst[1] / src[1], 0.0], [0.0, 0.0, dst[2] / src[2]]];
        mul3(&m_inv, &mul3(&d, &m))
    }

    /// The name the report writes.
    pub fn name(self) -> &'static str {
        match self {
            WhiteBalance::Bradford => "bradford",
            WhiteBalance::Cat02 => "cat02",
            WhiteBalance::None => "none",
        }
    }
}

/// Where a frame's colour space came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SpaceSource {
    /// The file says (an EXR's `chromaticities`, a Radiance `PRIMARIES` line).
    File,
    /// `--input-space`, which wins over the file.
    Option,
    /// The file says nothing: the format's standard (Rec.709 for OpenEXR,
    /// Radiance's primaries for `.hdr`).
    Assumed,
    /// The file's attribute cannot be used (see the note): the format's
    /// standard instead.
    Unusable,
}

/// What a decoder found about a frame's colour space.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FileSpace {
    /// The file gives these, and they are valid.
    Given(Chromaticities),
    /// The file gives these, and they cannot be used.
    Invalid(Chromaticities),
    /// The file says nothing.
    Absent,
}

impl FileSpace {
    /// A file's chromaticities, sorted into valid or not.
    pub fn of(c: Chromaticities) -> FileSpace {
        if c.is_valid() {
            FileSpace::Given(c)
        } else {
            FileSpace::Invalid(c)
        }
    }
}

/// How a frame's colour is read: its space, where that came from, and the
/// adaptation to the display's white.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct InputColour {
    /// The primaries and white the frame is read in.
    pub primaries: Chromaticities,
    /// Where they came from.
    pub source: SpaceSource,
    /// The adaptation to the display's white.
    pub white_balance: WhiteBalance,
}

impl InputColour {
    /// A frame read in `primaries` with the default adaptation.
    pub fn new(primaries: Chromaticities) -> InputColour {
        InputColour { primaries, source: SpaceSource::File, white_balance: WhiteBalance::default() }
    }

    /// Decides a frame's space: `--input-space` if given, else the file's,
    /// else `standard` (the format's).
    pub fn resolve(
        file: FileSpace,
        standard: Chromaticities,
        option: Option<InputSpace>,
        wb: WhiteBalance,
    ) -> Self {
        let (primaries, source) = match (option, file) {
            (Some(s), _) => (s.chromaticities(), SpaceSource::Option),
            (None, FileSpace::Given(c)) => (c, SpaceSource::File),
            (None, FileSpace::Invalid(_)) => (standard, SpaceSource::Unusable),
            (None, FileSpace::Absent) => (standard, SpaceSource::Assumed),
        };
        InputColour { primaries, source, white_balance: wb }
    }

    /// The named space of the primaries, `radiance` (Radiance's standard
    /// primaries, equal-energy white), or `custom`.
    pub fn space_name(&self) -> &'static str {
        match InputSpace::of(&self.primaries) {
            Some(s) => s.name(),
            None if self.primaries.approx_eq(&Chromaticities::RADIANCE) => "radiance",
            None => "custom",
        }
    }

    /// The conversion into the working space.
    pub fn conversion(&self) -> Conversion {
        Conversion::new(&self.primaries, self.white_balance)
    }
}

/// Linear RGB of one input space into the working space (Rec.709, D65),
/// with the luminance and scotopic weights that go with it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Conversion {
    /// Input RGB → working RGB, `None` when the input is the working space.
    pub to_working: Option<Mat3>,
    /// Photopic luminance (Y) weights on the *input* RGB: the light's own
    /// luminance, which the eye adapts to (the statistics'). The renderer
    /// takes luminance from the adapted working RGB, which differs from it
    /// by the adaptation's few per cent on saturated colours, never on greys.
    pub wy: [f32; 3],
    /// Scotopic weights on the working RGB (see [`super::scotopic_weights`]).
    pub scotopic_weights: [f32; 3],
}

impl Conversion {
    /// The conversion of `input` with adaptation `wb` to D65.
    pub fn new(input: &Chromaticities, wb: WhiteBalance) -> Conversion {
        let to_xyz = input.rgb_to_xyz();
        if input.is_rec709() {
            return Conversion {
                to_working: None,
                wy: [to_xyz[1][0] as f32, to_xyz[1][1] as f32, to_xyz[1][2] as f32],
                scotopic_weights: super::scotopic_weights(input, None),
            };
        }
        let cat = wb.matrix(input.white, Chromaticities::REC709.white);
        let adapted = mul3(&cat, &to_xyz);
        let from_xyz = invert3(&Chromaticities::REC709.rgb_to_xyz()).expect("Rec.709 invertible");
        Conversion {
            to_working: Some(mul3(&from_xyz, &adapted)),
            wy: [to_xyz[1][0] as f32, to_xyz[1][1] as f32, to_xyz[1][2] as f32],
            scotopic_weights: super::scotopic_weights(input, invert3(&cat).as_ref()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_named_space_is_valid_and_found_by_its_names() {
        for s in InputSpace::ALL {
            assert!(s.chromaticities().is_valid(), "{s}");
            assert_eq!(InputSpace::parse(s.name()), Some(s));
            for a in s.aliases() {
                assert_eq!(InputSpace::parse(a), Some(s), "{a}");
            }
            assert_eq!(InputSpace::of(&s.chromaticities()), Some(s));
        }
        assert_eq!(InputSpace::parse("ACES - ACES2065-1"), Some(InputSpace::Aces2065_1));
        assert_eq!(InputSpace::parse("linear rec.2020"), Some(InputSpace::Rec2020));
        assert_eq!(InputSpace::parse("rec601"), None);
    }

    #[test]
    fn a_neutral_of_every_space_is_neutral_in_the_working_space() {
        for s in InputSpace::ALL {
            for wb in [WhiteBalance::Bradford, WhiteBalance::Cat02] {
                let c = InputColour {
                    primaries: s.chromaticities(),
                    source: SpaceSource::Option,
                    white_balance: wb,
                };
                let conv = c.conversion();
                let v = conv.to_working.map_or([1.0; 3], |m| mul3v(&m, &[0.5, 0.5, 0.5]).map(|x| x * 2.0));
                for x in v {
                    assert!((x - 1.0).abs() < 1e-9, "{s} {wb:?}: {v:?}");
                }
                let y: f32 = conv.wy.iter().sum();
                assert!((y - 1.0).abs() < 1e-6, "{s}: grey keeps its luminance, {y}");
            }
            // Without adaptation an ACES or equal-energy white is tinted.
            let none = InputColour {
                primaries: s.chromaticities(),
                source: SpaceSource::Option,
                white_balance: WhiteBalance::None,
            };
            if let Some(m) = none.conversion().to_working {
                let v = mul3v(&m, &[1.0; 3]);
                let tinted = (v[0] - v[2]).abs() > 0.02;
                assert_eq!(tinted, !matches!(s, InputSpace::Rec2020 | InputSpace::P3D65), "{s}: {v:?}");
            }
        }
    }

    #[test]
    fn bradford_matches_the_published_d50_to_d65_matrix() {
        // Lindbloom's Bradford D50 → D65 matrix (whites of ASTM E308: x,y).
        let m = WhiteBalance::Bradford.matrix([0.3457, 0.3585], [0.3127, 0.3290]);
        let want = [
            [0.9555766, -0.0230393, 0.0631636],
            [-0.0282895, 1.0099416, 0.0210077],
            [0.0122982, -0.0204830, 1.3299098],
        ];
        for i in 0..3 {
            for j in 0..3 {
                assert!((m[i][j] - want[i][j]).abs() < 2e-3, "{i},{j}: {} vs {}", m[i][j], want[i][j]);
            }
        }
    }

    #[test]
    fn a_file_space_is_used_unless_the_option_says_otherwise() {
        let wb = WhiteBalance::Bradford;
        let ap0 = InputSpace::Aces2065_1.chromaticities();
        let got = InputColour::resolve(FileSpace::of(ap0), Chromaticities::REC709, None, wb);
        assert_eq!((got.source, got.space_name()), (SpaceSource::File, "aces2065-1"));
        let got =
            InputColour::resolve(FileSpace::of(ap0), Chromaticities::REC709, Some(InputSpace::Acescg), wb);
        assert_eq!((got.source, got.space_name()), (SpaceSource::Option, "acescg"));
        let bad =
            Chromaticities { red: [0.3, 0.3], green: [0.3, 0.3], blue: [0.2, 0.1], white: [0.31, 0.33] };
        let got = InputColour::resolve(FileSpace::of(bad), Chromaticities::REC709, None, wb);
        assert_eq!((got.source, got.space_name()), (SpaceSource::Unusable, "rec709"));
        let got = InputColour::resolve(FileSpace::Absent, Chromaticities::RADIANCE, None, wb);
        assert_eq!((got.source, got.space_name()), (SpaceSource::Assumed, "radiance"));
    }
}
