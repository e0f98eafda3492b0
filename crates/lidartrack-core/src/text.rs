//! Small parsing rules shared by the text readers (KITTI files, evaluation CSV), so that every
//! reader accepts the same spellings. In: one field as text; out: its value, or `None` so the
//! caller can name the file, line and field in its error.

/// An integer field. `3.0` is accepted as 3 (pandas writes integer columns that held a NaN as
/// floats, and some KITTI tools write frame numbers with a decimal point); a fraction, a value
/// beyond ±9·10¹⁵ (where `f64` stops being exact) or anything else is `None`.
pub fn integer(s: &str) -> Option<i64> {
    if let Ok(v) = s.parse::<i64>() {
        return Some(v);
    }
    match s.parse::<f64>() {
        Ok(v) if v.fract() == 0.0 && v.abs() < 9.0e15 => Some(v as i64),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::integer;

    #[test]
    fn integers_and_integral_floats_only() {
        assert_eq!(integer("42"), Some(42));
        assert_eq!(integer("-7"), Some(-7));
        assert_eq!(integer("3.0"), Some(3));
        assert_eq!(integer("-1e3"), Some(-1000));
        assert_eq!(integer("3.5"), None);
        assert_eq!(integer("1e16"), None);
        assert_eq!(integer("nan"), None);
        assert_eq!(integer("inf"), None);
        assert_eq!(integer(""), None);
        assert_eq!(integer("x"), None);
    }
}
