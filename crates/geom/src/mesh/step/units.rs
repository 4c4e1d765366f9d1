//! The length unit a STEP file declares, read from the raw entity text.
//!
//! truck-stepio ignores units, so this module finds the `LENGTH_UNIT` the
//! geometry's `GLOBAL_UNIT_ASSIGNED_CONTEXT` names and follows it to metres:
//! `SI_UNIT(prefix, .METRE.)` gives the SI prefix (`$` = none, `.MILLI.` = 10⁻³ …),
//! `CONVERSION_BASED_UNIT('INCH', #m)` with `#m = LENGTH_MEASURE_WITH_UNIT(
//! LENGTH_MEASURE(25.4), #base)` gives 25.4 × base. Only a small, string- and
//! comment-aware scanner is needed, not a full EXPRESS parser.

use std::collections::BTreeMap;

/// Entity bodies of the DATA section by instance id (`#12 = BODY;` → 12 → `BODY`).
pub(super) fn entities(text: &str) -> BTreeMap<u64, String> {
    let mut out = BTreeMap::new();
    let start = text.find("DATA;").map_or(0, |i| i + 5);
    let mut stmt = String::new();
    let mut chars = text[start..].chars().peekable();
    let mut in_string = false;
    while let Some(c) = chars.next() {
        if in_string {
            stmt.push(c);
            // `''` inside a string is an escaped quote, not the end.
            if c == '\'' {
                if chars.peek() == Some(&'\'') {
                    stmt.push('\'');
                    chars.next();
                } else {
                    in_string = false;
                }
            }
            continue;
        }
        match c {
            '\'' => {
                in_string = true;
                stmt.push(c);
            }
            '/' if chars.peek() == Some(&'*') => {
                chars.next();
                let mut prev = ' ';
                for d in chars.by_ref() {
                    if prev == '*' && d == '/' {
                        break;
                    }
                    prev = d;
                }
            }
            ';' => {
                let s = stmt.trim();
                if s == "ENDSEC" {
                    break;
                }
                if let Some((id, body)) = s.strip_prefix('#').and_then(|r| r.split_once('=')) {
                    if let Ok(id) = id.trim().parse::<u64>() {
                        out.insert(id, body.trim().to_string());
                    }
                }
                stmt.clear();
            }
            c if c.is_whitespace() => stmt.push(' '),
            c => stmt.push(c),
        }
    }
    out
}

/// The text between the parentheses after `keyword(` (balanced, strings skipped).
fn args_of<'a>(body: &'a str, keyword: &str) -> Option<&'a str> {
    let mut from = 0;
    while let Some(i) = body[from..].find(keyword) {
        let at = from + i;
        from = at + keyword.len();
        // Whole word only: `NAMED_UNIT` must not match inside `…_NAMED_UNIT`.
        let before = body[..at].chars().next_back();
        if before.is_some_and(|c| c.is_ascii_alphanumeric() || c == '_') {
            continue;
        }
        let rest = body[from..].trim_start();
        let Some(inner) = rest.strip_prefix('(') else {
            continue;
        };
        let open = body.len() - inner.len();
        let mut depth = 1;
        let mut in_string = false;
        for (k, c) in inner.char_indices() {
            match c {
                '\'' => in_string = !in_string,
                '(' if !in_string => depth += 1,
                ')' if !in_string => {
                    depth -= 1;
                    if depth == 0 {
                        return Some(&body[open..open + k]);
                    }
                }
                _ => {}
            }
        }
        return None;
    }
    None
}

/// Splits arguments at top-level commas.
fn split_args(args: &str) -> Vec<&str> {
    let mut out = Vec::new();
    let (mut depth, mut in_string, mut start) = (0, false, 0);
    for (k, c) in args.char_indices() {
        match c {
            '\'' => in_string = !in_string,
            '(' if !in_string => depth += 1,
            ')' if !in_string => depth -= 1,
            ',' if !in_string && depth == 0 => {
                out.push(args[start..k].trim());
                start = k + 1;
            }
            _ => {}
        }
    }
    out.push(args[start..].trim());
    out
}

fn reference(arg: &str) -> Option<u64> {
    arg.trim().strip_prefix('#')?.trim().parse().ok()
}

/// Metres per SI prefix.
fn si_prefix(prefix: &str) -> Option<f64> {
    Some(match prefix.trim() {
        "$" => 1.0,
        ".EXA." => 1e18,
        ".PETA." => 1e15,
        ".TERA." => 1e12,
        ".GIGA." => 1e9,
        ".MEGA." => 1e6,
        ".KILO." => 1e3,
        ".HECTO." => 1e2,
        ".DECA." => 1e1,
        ".DECI." => 1e-1,
        ".CENTI." => 1e-2,
        ".MILLI." => 1e-3,
        ".MICRO." => 1e-6,
        ".NANO." => 1e-9,
        ".PICO." => 1e-12,
        _ => return None,
    })
}

/// Metres per unit of the length-unit entity `id`; `None` if it is not one
/// scan2twin understands.
fn metres_of(entities: &BTreeMap<u64, String>, id: u64, depth: usize) -> Option<f64> {
    if depth > 8 {
        return None;
    }
    let body = entities.get(&id)?;
    if let Some(args) = args_of(body, "CONVERSION_BASED_UNIT") {
        let measure_id = reference(split_args(args).get(1)?)?;
        let measure = entities.get(&measure_id)?;
        let margs = split_args(args_of(measure, "LENGTH_MEASURE_WITH_UNIT")?);
        // The value is `LENGTH_MEASURE(25.4)`, `POSITIVE_LENGTH_MEASURE(…)` or a bare number.
        let value_text = margs.first()?;
        let number = value_text.rsplit('(').next()?.trim_end_matches(')').trim();
        let value: f64 = number.parse().ok()?;
        let base = metres_of(entities, reference(margs.get(1)?)?, depth + 1)?;
        let m = value * base;
        return (m.is_finite() && m > 0.0).then_some(m);
    }
    let args = split_args(args_of(body, "SI_UNIT")?);
    if args.get(1).map(|s| s.trim()) != Some(".METRE.") {
        return None;
    }
    si_prefix(args.first()?)
}

/// Metres per length unit of the file, or `None` when it declares none that is understood.
pub(super) fn length_unit_m(entities: &BTreeMap<u64, String>) -> Option<f64> {
    // The units the representation context assigns, in file order…
    let assigned = entities
        .values()
        .filter_map(|b| args_of(b, "GLOBAL_UNIT_ASSIGNED_CONTEXT"))
        .flat_map(|a| {
            let inner = a.trim().trim_start_matches('(').trim_end_matches(')');
            split_args(inner)
                .into_iter()
                .filter_map(reference)
                .collect::<Vec<_>>()
        });
    // …then, for files without a context, any length unit.
    let any = entities
        .iter()
        .filter(|(_, b)| args_of(b, "LENGTH_UNIT").is_some())
        .map(|(id, _)| *id);
    assigned
        .filter(|id| {
            entities
                .get(id)
                .is_some_and(|b| args_of(b, "LENGTH_UNIT").is_some())
        })
        .chain(any)
        .find_map(|id| metres_of(entities, id, 0))
}

/// Diagonal of the box around every `CARTESIAN_POINT` of the file (file units);
/// 0 when there are none.
pub(super) fn geometry_diagonal(entities: &BTreeMap<u64, String>) -> f64 {
    let mut min = [f64::INFINITY; 3];
    let mut max = [f64::NEG_INFINITY; 3];
    for body in entities.values() {
        let Some(args) = args_of(body, "CARTESIAN_POINT") else {
            continue;
        };
        let args = split_args(args);
        let Some(coords) = args.get(1) else { continue };
        let coords = coords.trim().trim_start_matches('(').trim_end_matches(')');
        for (k, c) in split_args(coords).iter().take(3).enumerate() {
            if let Ok(v) = c.parse::<f64>() {
                if v.is_finite() {
                    min[k] = min[k].min(v);
                    max[k] = max[k].max(v);
                }
            }
        }
    }
    let d2: f64 = (0..3)
        .filter(|&k| max[k] >= min[k])
        .map(|k| (max[k] - min[k]).powi(2))
        .sum();
    d2.sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit(data: &str) -> Option<f64> {
        length_unit_m(&entities(&format!(
            "ISO-10303-21;\nHEADER;\nENDSEC;\nDATA;\n{data}\nENDSEC;\nEND-ISO-10303-21;\n"
        )))
    }

    #[test]
    fn diagonal_of_all_points() {
        let e =
            entities("DATA;\n#1 = CARTESIAN_POINT('',(0.,0.,0.));\n#2 = CARTESIAN_POINT('a,b',(3.,4.,0.));\nENDSEC;");
        assert!((geometry_diagonal(&e) - 5.0).abs() < 1e-12);
    }

    #[test]
    fn si_units() {
        assert_eq!(
            unit("#1 = ( LENGTH_UNIT() NAMED_UNIT(*) SI_UNIT(.MILLI.,.METRE.) );"),
            Some(1e-3)
        );
        assert_eq!(
            unit("#1 = ( LENGTH_UNIT() NAMED_UNIT(*) SI_UNIT($,.METRE.) );"),
            Some(1.0)
        );
        assert_eq!(
            unit("#1 = ( NAMED_UNIT(*) PLANE_ANGLE_UNIT() SI_UNIT($,.RADIAN.) );"),
            None
        );
    }

    #[test]
    fn conversion_based_units_follow_the_context() {
        let data = "#5 = ( LENGTH_UNIT() NAMED_UNIT(*) SI_UNIT($,.METRE.) );\n\
            #10 = ( LENGTH_UNIT() NAMED_UNIT(*) SI_UNIT(.MILLI.,.METRE.) );\n\
            #11 = LENGTH_MEASURE_WITH_UNIT(LENGTH_MEASURE(25.4),#10);\n\
            #12 = ( CONVERSION_BASED_UNIT('INCH /* not a comment */ ;',#11) LENGTH_UNIT() NAMED_UNIT(#13) );\n\
            /* a comment; with a semicolon */\n\
            #20 = ( GEOMETRIC_REPRESENTATION_CONTEXT(3) GLOBAL_UNIT_ASSIGNED_CONTEXT((#12,#30,#31)) REPRESENTATION_CONTEXT('',''));";
        let got = unit(data).unwrap();
        assert!((got - 0.0254).abs() < 1e-12, "{got}");
    }
}
