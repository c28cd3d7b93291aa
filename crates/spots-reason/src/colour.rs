//! Colour values compared as colours: "navy" is near "black", "ivory" near "white", and
//! "light" versus "dark" is a lightness, which sentence embeddings barely see.
//!
//! Names are CSS/X11 colour names (`csscolorparser`), written with or without spaces
//! ("hot pink" = `hotpink`), optionally after a `light`/`pale`/`pastel`/`dark`/`deep`
//! modifier that moves the lightness, or a `#rrggbb` code. They are compared in OKLab, a perceptual space in
//! which Euclidean distance follows how different two colours look.

/// OKLab distance at which two colours count as unrelated (similarity 0). Black to white
/// is 1.0; red to crimson about 0.1; navy to black about 0.27.
const UNRELATED: f64 = 0.5;
/// How much a `light`/`dark` modifier moves a colour's OKLab lightness (0 black, 1 white).
const MODIFIER_LIGHTNESS: f32 = 0.2;

/// A colour in OKLab: `[L, a, b]`.
pub(crate) type Lab = [f32; 3];

/// The colour a value names, if it names one.
pub(crate) fn parse(value: &str) -> Option<Lab> {
    let v = value.trim().to_lowercase().replace(['_', '-'], " ");
    let words: Vec<&str> = v.split_whitespace().collect();
    if words.is_empty() || words.len() > 3 {
        return None;
    }
    // A modifier moves the base colour's lightness, unless the name table has a compound
    // that does so already ("light blue" is `lightblue`). CSS's `darkgray` is lighter than
    // its `gray`, which no one means by "dark gray": a compound counts only if it moves the
    // lightness the way the modifier says.
    let shift = match words[0] {
        "light" | "pale" | "pastel" => Some(MODIFIER_LIGHTNESS),
        "dark" | "deep" => Some(-MODIFIER_LIGHTNESS),
        _ => None,
    };
    let whole = named(&words.concat());
    if let (Some(shift), Some(base)) = (shift, named(&words[1..].concat())) {
        if let Some(c) = whole
            && (c[0] - base[0]) * shift > 0.0
        {
            return Some(c);
        }
        let [l, a, b] = base;
        return Some([(l + shift).clamp(0.0, 1.0), a, b]);
    }
    whole
}

/// Similarity of two colours' lightness alone, in [0, 1] (0 at [`UNRELATED`] apart).
pub(crate) fn lightness_similarity(x: &Lab, y: &Lab) -> f64 {
    (1.0 - f64::from((x[0] - y[0]).abs()) / UNRELATED).max(0.0)
}

/// Common colour names of clothes and household goods that the CSS table lacks, as sRGB hex.
const EXTRA: &[(&str, &str)] = &[
    ("cream", "#fffdd0"),
    ("offwhite", "#f8f8f0"),
    ("charcoal", "#36454f"),
    ("burgundy", "#800020"),
    ("wine", "#722f37"),
    ("mustard", "#ffdb58"),
    ("taupe", "#483c32"),
    ("mauve", "#e0b0ff"),
    ("rust", "#b7410e"),
    ("emerald", "#50c878"),
    ("denim", "#1560bd"),
    ("camel", "#c19a6b"),
    ("lilac", "#c8a2c8"),
    ("clear", "#f5f5f5"),
    ("transparent", "#f5f5f5"),
];

fn named(name: &str) -> Option<Lab> {
    if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '#') {
        return None;
    }
    let name = EXTRA
        .iter()
        .find(|(n, _)| *n == name)
        .map_or(name, |(_, hex)| hex);
    let c = csscolorparser::parse(name).ok()?;
    let [l, a, b, _] = c.to_oklaba();
    Some([l, a, b])
}

/// Similarity of two colours in [0, 1]: 1 for the same colour, 0 at [`UNRELATED`] apart.
pub(crate) fn similarity(x: &Lab, y: &Lab) -> f64 {
    let d = x
        .iter()
        .zip(y)
        .map(|(p, q)| f64::from(p - q).powi(2))
        .sum::<f64>()
        .sqrt();
    (1.0 - d / UNRELATED).max(0.0)
}

/// Whether a colour is light (OKLab lightness above the middle grey's).
pub(crate) fn is_light(c: &Lab) -> bool {
    c[0] > 0.6
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sim(a: &str, b: &str) -> f64 {
        similarity(&parse(a).expect(a), &parse(b).expect(b))
    }

    #[test]
    fn names_modifiers_and_codes_parse() {
        assert!(parse("Dark Gray").is_some());
        assert!(parse("light_blue").is_some());
        assert!(parse("#ff0000").is_some());
        assert!(parse("pale crimson").is_some());
        assert!(parse("fairy tale").is_none());
        assert!(parse("").is_none());
    }

    #[test]
    fn similarity_follows_appearance() {
        assert!(sim("red", "crimson") > sim("red", "green"));
        assert!(sim("navy", "black") > sim("navy", "white"));
        assert!(sim("ivory", "white") > sim("ivory", "black"));
        assert!(sim("dark gray", "black") > sim("dark gray", "white"));
        assert!((sim("blue", "blue") - 1.0).abs() < 1e-9);
        assert!(is_light(&parse("beige").expect("beige")));
        assert!(!is_light(&parse("navy").expect("navy")));
    }
}
