//! The closed choices of the command line, as clap `ValueEnum`s: clap refuses any other
//! word (exit 2, listing the choices), and each converts into the core's own type, so no
//! flag is a string compared by hand with a silent fallback.

use clap::ValueEnum;
use xrheo_core::deconvolve::Solver;
use xrheo_core::geom::Axis;
use xrheo_core::stack::Normalisation;

/// `--solver`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SolverArg {
    /// Clarabel's interior-point QP on a certified working set.
    Clarabel,
    /// FISTA with Newton steps on its free set.
    Fast,
    /// Clarabel where its working set certifies, the fast solver where it does not.
    Auto,
}

impl From<SolverArg> for Solver {
    fn from(s: SolverArg) -> Self {
        match s {
            SolverArg::Clarabel => Solver::Clarabel,
            SolverArg::Fast => Solver::Fast,
            SolverArg::Auto => Solver::Auto,
        }
    }
}

/// `--normalisation`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum NormalisationArg {
    /// Chosen per view from the data: the temporal mean where it keeps little of a frame's
    /// texture, flat-field log otherwise (the default).
    Auto,
    /// `L = ln(I / mean_t I)` (eq. 3.7).
    MeanIntensity,
    /// `L = ln I − mean_t ln I`.
    MeanLog,
    /// Flat-field `L = ln(I / I0)`.
    Log,
}

impl From<NormalisationArg> for Normalisation {
    fn from(n: NormalisationArg) -> Self {
        match n {
            NormalisationArg::Auto => Normalisation::Auto,
            NormalisationArg::MeanIntensity => Normalisation::MeanIntensity,
            NormalisationArg::MeanLog => Normalisation::MeanLog,
            NormalisationArg::Log => Normalisation::Log,
        }
    }
}

/// `--model`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ModelArg {
    /// The one-point model for a single pair, the full PDF with more.
    Auto,
    /// Always the full PDF.
    Full,
    /// Always the one-point model.
    Rigid,
    /// The PDF on the two rows or columns that hold its mean: no spread across one axis.
    Band,
    /// A Gaussian of its own mean and width per axis and, where both spread, the axes'
    /// correlation (four or five parameters), kept where it explains C within the noise
    /// of the window's blocks of pairs, the full PDF elsewhere.
    Gaussian,
}

impl From<ModelArg> for xrheo_core::deconvolve::Model {
    fn from(m: ModelArg) -> Self {
        use xrheo_core::deconvolve::Model;
        match m {
            ModelArg::Auto => Model::Auto,
            ModelArg::Full => Model::Full,
            ModelArg::Rigid => Model::Rigid,
            ModelArg::Band => Model::Band,
            ModelArg::Gaussian => Model::Gaussian,
        }
    }
}

/// `--alpha-rule`: how α is set per window.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum AlphaRuleArg {
    /// `--alpha` (or the file's) for every window.
    Fixed,
    /// Per window by two-fold cross-validation over the blocks of its pairs.
    CrossValidated,
}

impl From<AlphaRuleArg> for xrheo_core::deconvolve::AlphaRule {
    fn from(m: AlphaRuleArg) -> Self {
        use xrheo_core::deconvolve::AlphaRule;
        match m {
            AlphaRuleArg::Fixed => AlphaRule::Fixed,
            AlphaRuleArg::CrossValidated => AlphaRule::CrossValidated,
        }
    }
}

/// `--pixel-noise`: what to do with the pixel-noise spike at zero shift of A.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum PixelNoiseArg {
    /// Remove it (the default).
    Remove,
    /// Keep it.
    Keep,
}

impl From<PixelNoiseArg> for bool {
    fn from(p: PixelNoiseArg) -> Self {
        p == PixelNoiseArg::Remove
    }
}

/// An `on|off` switch.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Switch {
    /// On.
    On,
    /// Off.
    Off,
}

impl From<Switch> for bool {
    fn from(s: Switch) -> Self {
        s == Switch::On
    }
}

/// `--axis`: a lab axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum AxisArg {
    /// X.
    #[value(name = "X")]
    X,
    /// Y.
    #[value(name = "Y")]
    Y,
    /// Z.
    #[value(name = "Z")]
    Z,
}

impl From<AxisArg> for Axis {
    fn from(a: AxisArg) -> Self {
        match a {
            AxisArg::X => Axis::X,
            AxisArg::Y => Axis::Y,
            AxisArg::Z => Axis::Z,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_choice_parses_by_its_documented_word_and_converts() {
        assert_eq!(Solver::from(SolverArg::from_str("clarabel", false).unwrap()), Solver::Clarabel);
        assert_eq!(Solver::from(SolverArg::from_str("fast", false).unwrap()), Solver::Fast);
        for (word, n) in [
            ("auto", Normalisation::Auto),
            ("mean-intensity", Normalisation::MeanIntensity),
            ("mean-log", Normalisation::MeanLog),
            ("log", Normalisation::Log),
        ] {
            assert_eq!(Normalisation::from(NormalisationArg::from_str(word, false).unwrap()), n);
        }
        assert!(bool::from(PixelNoiseArg::from_str("remove", false).unwrap()));
        assert!(!bool::from(PixelNoiseArg::from_str("keep", false).unwrap()));
        assert!(bool::from(Switch::from_str("on", false).unwrap()));
        assert!(!bool::from(Switch::from_str("off", false).unwrap()));
        assert_eq!(Axis::from(AxisArg::from_str("Y", false).unwrap()), Axis::Y);
        assert!(SolverArg::from_str("clarabell", false).is_err());
    }
}
