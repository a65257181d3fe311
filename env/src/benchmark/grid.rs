//! The text form of a list of speeds or gains, as the command line and the study files give
//! it: `start:stop:step` (inclusive) or `a,b,c`.

/// Parse `start:stop:step` (inclusive) or a comma list `a,b,c` of positive numbers.
pub fn parse_range(text: &str) -> Result<Vec<f64>, String> {
    let bad = |why: &str| {
        format!("{text:?}: {why} (expected start:stop:step or a,b,c of positive numbers)")
    };
    let num = |s: &str| {
        s.trim()
            .parse::<f64>()
            .map_err(|_| bad("not a number"))
            .and_then(|x| {
                if x.is_finite() && x > 0.0 {
                    Ok(x)
                } else {
                    Err(bad("values must be finite and > 0"))
                }
            })
    };
    let parts: Vec<&str> = text.split(':').collect();
    let values = match parts.as_slice() {
        [start, stop, step] => {
            let (a, b, h) = (num(start)?, num(stop)?, num(step)?);
            if b < a {
                return Err(bad("stop < start"));
            }
            let n = ((b - a) / h + 1e-9).floor() as usize;
            if n > 100_000 {
                return Err(bad("more than 100000 values"));
            }
            // Round to 1e-9 so that 0.25 * j prints as written.
            (0..=n)
                .map(|j| ((a + j as f64 * h) * 1e9).round() / 1e9)
                .collect()
        }
        [_] => text.split(',').map(num).collect::<Result<Vec<_>, _>>()?,
        _ => return Err(bad("malformed")),
    };
    if values.is_empty() {
        return Err(bad("empty"));
    }
    Ok(values)
}

#[cfg(test)]
mod tests {
    use super::parse_range;

    #[test]
    fn ranges_parse() {
        assert_eq!(parse_range("100:600:10").unwrap().len(), 51);
        let kis = parse_range("0.25:10:0.25").unwrap();
        assert_eq!(kis.len(), 40);
        assert_eq!(kis[39], 10.0);
        assert_eq!(kis[8], 2.25);
        assert_eq!(parse_range("105,255").unwrap(), vec![105.0, 255.0]);
        assert!(parse_range("1:0:1").is_err());
        assert!(parse_range("a").is_err());
        assert!(parse_range("-1").is_err());
    }
}
