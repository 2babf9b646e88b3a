//! The planning flags, declared once for the `vitastar` command and astar-search: how a map
//! becomes the searched grid ([`GridArgs`]), how a query is searched ([`SearchArgs`]), and the
//! parser of planner names ([`planner_parser`]).
//!
//! Every flag has an environment variable (`VITASTAR_…`), which is how the deployment configures
//! astar-search (`deploy/config/astar-search.env`).

use vitastar_core::GridOptions;
use vitastar_core::path::shorten::DEFAULT_WINDOW;
use vitastar_core::plan::PlanOptions;
use vitastar_core::search::Alpha;
use vitastar_proto::Planner;

/// The parser of a `--planner` value: one of [`Planner::ALL`] by its wire name, each listed in
/// `--help` with its description.
pub fn planner_parser() -> impl clap::builder::TypedValueParser<Value = Planner> {
    use clap::builder::{PossibleValue, PossibleValuesParser, TypedValueParser};
    PossibleValuesParser::new(
        Planner::ALL.map(|p| PossibleValue::new(p.as_str()).help(p.description())),
    )
    .map(|name| name.parse::<Planner>().expect("one of the possible values"))
}

/// How an occupancy map becomes the grid the planners search.
#[derive(clap::Args, Clone, Copy, Debug, PartialEq)]
pub struct GridArgs {
    /// Occupancy threshold in percent: a known cell with occupancy >= this is an obstacle.
    #[arg(
        long,
        default_value_t = 65.0,
        value_name = "PERCENT",
        env = "VITASTAR_THRESHOLD"
    )]
    pub threshold: f64,
    /// Treat unknown cells as free (by default they are obstacles).
    #[arg(long, env = "VITASTAR_ALLOW_UNKNOWN")]
    pub allow_unknown: bool,
    /// Grow obstacles by this radius, in metres (the robot's footprint radius; 0 = none).
    #[arg(
        long,
        default_value_t = 0.0,
        value_name = "METRES",
        env = "VITASTAR_INFLATION_RADIUS"
    )]
    pub inflation_radius: f64,
}

impl GridArgs {
    /// The grid options these flags stand for.
    pub fn options(&self) -> GridOptions {
        GridOptions {
            threshold: self.threshold,
            allow_unknown: self.allow_unknown,
            inflation_radius_m: self.inflation_radius,
        }
    }
}

/// How a query is searched: the grid, the guided key's α, the goal tolerance, the expansion
/// limit and the path shortening.
#[derive(clap::Args, Clone, Copy, Debug, PartialEq)]
pub struct SearchArgs {
    #[command(flatten)]
    pub grid: GridArgs,
    /// Weight α of g in the guided search key (Neural A*'s g_ratio), for vit, cnn and wastar: `auto`
    /// (chosen by map size, the rule stated in vitastar_core::search::alpha) or a number in
    /// [0, 1]; lower is greedier.
    #[arg(
        long,
        default_value = "auto",
        value_name = "auto|A",
        env = "VITASTAR_ALPHA"
    )]
    pub alpha: Alpha,
    /// Guidance of the wastar planner, the same in every cell: a number in (0, 1], snapped to
    /// the 1/65535 cost grid (vitastar_core::cost::WASTAR_GUIDANCE says why the default).
    #[arg(
        long,
        default_value_t = vitastar_core::cost::WASTAR_GUIDANCE,
        value_parser = vitastar_core::cost::parse_constant,
        value_name = "C",
        env = "VITASTAR_WASTAR_GUIDANCE"
    )]
    pub wastar_guidance: f32,
    /// Goal tolerance in metres: a blocked goal moves to the nearest free cell within it
    /// (nav2's `tolerance`). For astar-search, the tolerance of queries that give none.
    #[arg(
        long,
        default_value_t = 0.0,
        value_name = "METRES",
        env = "VITASTAR_TOLERANCE"
    )]
    pub tolerance: f64,
    /// Stop a search after this many expansions (no plan; astar-search answers TIMEOUT).
    /// Default: no limit.
    #[arg(long, value_name = "N", env = "VITASTAR_MAX_EXPANSIONS")]
    pub max_expansions: Option<usize>,
    /// Lookahead of the path shortening after the search, in path cells (0 = off): stretches of
    /// the found path are replaced by octile-shortest ones through free cells; optimal paths
    /// (astar, dijkstra) are left as they are. Plans keep the search's own length as
    /// `search_cost`. Why the default: vitastar_core::path::shorten::DEFAULT_WINDOW.
    #[arg(
        long,
        default_value_t = DEFAULT_WINDOW,
        value_name = "CELLS",
        env = "VITASTAR_SHORTEN_WINDOW"
    )]
    pub shorten_window: usize,
}

impl SearchArgs {
    /// The options of a planning query these flags stand for.
    pub fn plan_options(&self) -> PlanOptions {
        PlanOptions {
            tolerance_m: self.tolerance,
            max_expansions: self.max_expansions,
            shorten_window: self.shorten_window,
        }
    }

    /// Refuses values the parser lets through: an α outside [0, 1], a negative or non-finite
    /// tolerance.
    pub fn validate(&self) -> anyhow::Result<()> {
        if let Alpha::Fixed(a) = self.alpha {
            Alpha::fixed(a).map_err(|e| anyhow::anyhow!("--alpha: {e}"))?;
        }
        if !(self.tolerance.is_finite() && self.tolerance >= 0.0) {
            anyhow::bail!("--tolerance must be metres >= 0, got {}", self.tolerance);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use clap::Parser;

    use super::*;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        search: SearchArgs,
    }

    #[test]
    fn defaults_are_the_core_defaults() {
        let a = Cli::parse_from(["x"]).search;
        assert_eq!(a.plan_options(), PlanOptions::default());
        assert_eq!(a.grid.options(), GridOptions::default());
        assert_eq!(a.alpha, Alpha::default());
        a.validate().unwrap();
    }

    #[test]
    fn planners_parse_by_their_wire_names() {
        #[derive(Parser)]
        struct Pick {
            #[arg(long, value_parser = planner_parser(), value_delimiter = ',')]
            planner: Vec<Planner>,
        }
        let names = Planner::ALL.map(Planner::as_str).join(",");
        let got = Pick::parse_from(["x", "--planner", &names]).planner;
        assert_eq!(got, Planner::ALL);
        assert!(Pick::try_parse_from(["x", "--planner", "rrt"]).is_err());
    }

    #[test]
    fn out_of_range_values_are_refused() {
        let a = Cli::parse_from(["x", "--tolerance=-1"]).search;
        assert!(a.validate().is_err());
    }
}
