//! The options every figure takes, and the one check that a figure can honour them: axis
//! ranges by the axis's name (`--range y=-0.2:0.3`), the aspect (`--aspect equal|auto`), a
//! fixed colour scale (`--color-range 0:5`) and the size of the text (`--font-size 18`).
//!
//! Owns the options' values, their parsing from the words the CLI and Python share, and the
//! refusal of an option a figure cannot honour (a range on an axis it does not have, equal
//! scale across axes in different units, a colour range on a figure without a colour scale):
//! never a silent reinterpretation. Each figure says what it accepts ([`Accepts`]) and reads
//! the options while it draws; this module draws nothing.

/// How a figure's axes are scaled against each other.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Aspect {
    /// A metre is as long across as up (a circle is drawn as a circle).
    Equal,
    /// Each axis spans what it shows.
    Auto,
}

/// The options of one figure. `Default` is every figure's own look.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Style {
    /// The tick labels' size in pixels (PNG) or user units (SVG, PDF); titles, axis names and
    /// label areas keep their proportion to it. `None`: the figure's own size.
    pub font_size: Option<f64>,
    /// Axis ranges by the axis's name, in the unit the axis shows.
    pub ranges: Vec<AxisRange>,
    /// `None`: the figure's own (trajectories and maps: [`Aspect::Auto`]).
    pub aspect: Option<Aspect>,
    /// The colour scale's ends, the same on every panel (values beyond them take the end's
    /// colour). `None`: from zero to the largest value drawn.
    pub color_range: Option<(f64, f64)>,
}

/// An axis's name and the range asked for it.
pub type AxisRange = (String, (f64, f64));

/// What a figure can honour: the names of its axes, whether it can draw at equal scale
/// (`Err`: why not, in words), whether it has a colour scale.
#[derive(Debug, Clone, PartialEq)]
pub struct Accepts {
    pub axes: Vec<String>,
    pub equal: Result<(), String>,
    pub colour: bool,
}

/// How the options are spelled by one front end, for its messages.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StyleFlags {
    pub figure: &'static str,
    pub range: &'static str,
    pub aspect: &'static str,
    pub color_range: &'static str,
    pub font_size: &'static str,
}

/// The CLI's spelling.
pub const CLI_FLAGS: StyleFlags = StyleFlags {
    figure: "--figure",
    range: "--range",
    aspect: "--aspect",
    color_range: "--color-range",
    font_size: "--font-size",
};

/// The Python package's spelling (keys of `figure_style`).
pub const PYTHON_FLAGS: StyleFlags = StyleFlags {
    figure: "figure",
    range: "figure_style['range']",
    aspect: "figure_style['aspect']",
    color_range: "figure_style['color_range']",
    font_size: "figure_style['font_size']",
};

/// Text sizes scaled from a figure's own tick size to the one asked for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fonts {
    scale: f64,
}

impl Fonts {
    /// A size the figure draws at `base` pixels when its ticks are at their own size.
    pub fn px(&self, base: f64) -> f64 {
        base * self.scale
    }
    /// A title's size: `base` scaled, but no larger than fits `text` on one line of `width`
    /// pixels (the embedded font's characters average about 0.55 of its size across).
    pub fn title(&self, base: f64, text: &str, width: u32) -> f64 {
        let chars = text.chars().count().max(1) as f64;
        self.px(base).min(f64::from(width) / (0.58 * chars))
    }
    /// A label area or margin of `base` pixels, grown with the text it holds.
    pub fn area(&self, base: u32) -> u32 {
        (f64::from(base) * self.scale.max(1.0)).round() as u32
    }
}

/// The smallest and largest tick size accepted (pixels).
pub const FONT_SIZES: (f64, f64) = (4.0, 72.0);

impl Style {
    /// The text sizes of a figure whose ticks are `tick` pixels by default.
    pub fn fonts(&self, tick: f64) -> Fonts {
        Fonts {
            scale: self.font_size.map_or(1.0, |s| s / tick),
        }
    }

    /// The range asked for axis `name`, if any.
    pub fn range(&self, name: &str) -> Option<(f64, f64)> {
        self.ranges.iter().find(|(n, _)| n == name).map(|(_, r)| *r)
    }

    /// The range of axis `name`: the one asked for, else `auto`.
    pub fn range_or(&self, name: &str, auto: (f64, f64)) -> (f64, f64) {
        self.range(name).unwrap_or(auto)
    }

    /// Whether the figure draws at equal scale (`default`: its own choice).
    pub fn equal(&self, default: Aspect) -> bool {
        self.aspect.unwrap_or(default) == Aspect::Equal
    }

    /// The colour scale's ends: the one asked for, else `0..max` (`0..1` when nothing is
    /// drawn).
    pub fn colours(&self, max: f64) -> (f64, f64) {
        self.color_range
            .unwrap_or((0.0, if max > 0.0 { max } else { 1.0 }))
    }

    /// Refuse what the figure cannot honour, in words naming the option as `flags` spells it.
    pub fn check(&self, accepts: &Accepts, flags: StyleFlags) -> Result<(), String> {
        for (name, _) in &self.ranges {
            if !accepts.axes.iter().any(|a| a == name) {
                return Err(format!(
                    "{} {name}=…: this figure has no axis {name}; its axes are {}",
                    flags.range,
                    accepts.axes.join(", ")
                ));
            }
        }
        if self.aspect == Some(Aspect::Equal)
            && let Err(why) = &accepts.equal
        {
            return Err(format!(
                "{} equal: this figure cannot be drawn at equal scale: {why}",
                flags.aspect
            ));
        }
        if self.color_range.is_some() && !accepts.colour {
            return Err(format!(
                "{}: this figure has no colour scale (domain maps and synergy figures have one)",
                flags.color_range
            ));
        }
        Ok(())
    }
}

/// A number, finite.
fn number(text: &str, what: &str) -> Result<f64, String> {
    match text.trim().parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(format!("{what}: `{text}` is not a finite number")),
    }
}

/// `LO:HI` with `LO < HI`, both finite.
pub fn parse_interval(text: &str, flag: &str) -> Result<(f64, f64), String> {
    let Some((lo, hi)) = text.split_once(':') else {
        return Err(format!("{flag} {text}: expected LO:HI, e.g. 0:5"));
    };
    check_interval(number(lo, flag)?, number(hi, flag)?, flag)
}

/// The largest magnitude of a range's ends, in the axis's unit. A span near the largest
/// double made plotters' tick search run without end; a million metres (or m/s, or cm) is far
/// beyond anything a figure of running shows.
pub const MAX_END: f64 = 1e6;

/// An interval `lo < hi`, both finite and within [`MAX_END`].
pub fn check_interval(lo: f64, hi: f64, flag: &str) -> Result<(f64, f64), String> {
    if !(lo.is_finite() && hi.is_finite()) {
        Err(format!("{flag} {lo}:{hi}: the ends must be finite numbers"))
    } else if lo.abs() > MAX_END || hi.abs() > MAX_END {
        Err(format!(
            "{flag} {lo:e}:{hi:e}: the ends must lie within ±{MAX_END:e} of zero"
        ))
    } else if lo < hi {
        Ok((lo, hi))
    } else {
        Err(format!(
            "{flag} {lo}:{hi}: the range is empty (LO must be below HI)"
        ))
    }
}

/// `NAME=LO:HI[,NAME=LO:HI…]`: axis ranges by name, each name once.
pub fn parse_ranges(text: &str, flag: &str) -> Result<Vec<AxisRange>, String> {
    let mut out: Vec<AxisRange> = Vec::new();
    for part in text.split(',') {
        let Some((name, interval)) = part.split_once('=') else {
            return Err(format!(
                "{flag} {part}: expected NAME=LO:HI, e.g. y=-0.2:0.3"
            ));
        };
        let name = name.trim();
        if name.is_empty() || !name.chars().all(|c| c.is_alphanumeric() || c == '_') {
            return Err(format!("{flag} {part}: `{name}` is not an axis name"));
        }
        if out.iter().any(|(n, _)| n == name) {
            return Err(format!("{flag}: axis {name} is given twice"));
        }
        out.push((name.to_string(), parse_interval(interval, flag)?));
    }
    Ok(out)
}

/// A colour range: `LO:HI` with `0 <= LO < HI` (the scale is a distance).
pub fn parse_color_range(text: &str, flag: &str) -> Result<(f64, f64), String> {
    let (lo, hi) = parse_interval(text, flag)?;
    check_color_range(lo, hi, flag)
}

/// A colour range `0 <= lo < hi`.
pub fn check_color_range(lo: f64, hi: f64, flag: &str) -> Result<(f64, f64), String> {
    let (lo, hi) = check_interval(lo, hi, flag)?;
    if lo < 0.0 {
        return Err(format!(
            "{flag} {lo}:{hi}: the colour scale is a distance; LO must be at least 0"
        ));
    }
    Ok((lo, hi))
}

/// `equal` or `auto`.
pub fn parse_aspect(text: &str, flag: &str) -> Result<Aspect, String> {
    match text.trim() {
        "equal" => Ok(Aspect::Equal),
        "auto" => Ok(Aspect::Auto),
        other => Err(format!("{flag} {other}: expected equal or auto")),
    }
}

/// A tick size in pixels within [`FONT_SIZES`].
pub fn check_font_size(size: f64, flag: &str) -> Result<f64, String> {
    let (lo, hi) = FONT_SIZES;
    if size.is_finite() && (lo..=hi).contains(&size) {
        Ok(size)
    } else {
        Err(format!(
            "{flag} {size}: the tick labels' size must be from {lo} to {hi} pixels"
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_parse_and_refuse_in_words() {
        let r = parse_ranges("y=-0.2:0.3, z=0:1.5", "--range").unwrap();
        assert_eq!(r, vec![("y".into(), (-0.2, 0.3)), ("z".into(), (0.0, 1.5))]);
        for (bad, says) in [
            ("y", "expected NAME=LO:HI"),
            ("y=1:1", "empty"),
            ("y=0:inf", "not a finite number"),
            ("y=0:1,y=2:3", "given twice"),
            ("x=-1e308:1e308", "within ±1e6"),
            ("=0:1", "not an axis name"),
            ("y=0..1", "expected LO:HI"),
        ] {
            let e = parse_ranges(bad, "--range").unwrap_err();
            assert!(e.contains(says), "{bad}: {e}");
        }
        assert!(
            parse_color_range("-1:2", "--color-range")
                .unwrap_err()
                .contains("at least 0")
        );
        assert_eq!(parse_aspect("equal", "--aspect").unwrap(), Aspect::Equal);
        assert!(parse_aspect("square", "--aspect").is_err());
        assert!(check_font_size(3.0, "--font-size").is_err());
        assert!(check_font_size(f64::NAN, "--font-size").is_err());
        assert_eq!(check_font_size(18.0, "--font-size").unwrap(), 18.0);
    }

    #[test]
    fn a_figure_refuses_what_it_cannot_honour() {
        let accepts = Accepts {
            axes: vec!["x".into(), "y".into()],
            equal: Err("Δxd is in m/s, Δz in m".into()),
            colour: false,
        };
        let with = |s: Style| s.check(&accepts, CLI_FLAGS);
        assert!(with(Style::default()).is_ok());
        let e = with(Style {
            ranges: vec![("q".into(), (0.0, 1.0))],
            ..Style::default()
        })
        .unwrap_err();
        assert!(e.contains("no axis q") && e.contains("x, y"), "{e}");
        let e = with(Style {
            aspect: Some(Aspect::Equal),
            ..Style::default()
        })
        .unwrap_err();
        assert!(e.contains("m/s"), "{e}");
        assert!(
            with(Style {
                aspect: Some(Aspect::Auto),
                ..Style::default()
            })
            .is_ok()
        );
        let e = with(Style {
            color_range: Some((0.0, 1.0)),
            ..Style::default()
        })
        .unwrap_err();
        assert!(e.contains("no colour scale"), "{e}");
    }

    #[test]
    fn fonts_scale_from_the_figures_own_tick_size() {
        let s = Style {
            font_size: Some(21.0),
            ..Style::default()
        };
        let f = s.fonts(14.0);
        assert_eq!(f.px(14.0), 21.0);
        assert_eq!(f.px(22.0), 33.0);
        assert_eq!(f.area(40), 60);
        // Smaller text keeps the label areas (they never shrink below the figure's own).
        let small = Style {
            font_size: Some(7.0),
            ..Style::default()
        };
        assert_eq!(small.fonts(14.0).area(40), 40);
        assert_eq!(Style::default().fonts(14.0).px(16.0), 16.0);
        // A title keeps its size where it fits and shrinks to one line where it would not.
        assert_eq!(f.title(22.0, "short", 1000), 33.0);
        let long = "x".repeat(100);
        assert!(f.title(22.0, &long, 1000) * 0.58 * 100.0 <= 1000.0 + 1e-9);
    }
}
