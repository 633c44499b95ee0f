//! Parameter files as ground stations save them: QGroundControl's `.params` (PX4 and
//! ArduPilot) and ArduPilot's `.param` / `.parm` (Mission Planner, MAVProxy).
//!
//! QGroundControl writes one tab-separated line per parameter, `vehicle component NAME VALUE
//! TYPE`, after `#` comment lines. Mission Planner writes `NAME,VALUE`, MAVProxy `NAME VALUE`
//! (sometimes with a trailing comment after `#`). One reader takes all three, line by line: a
//! line that is none of them is an error naming its number, because a parameter silently
//! dropped could be the one that says which frame this is. A name given twice keeps its first
//! value and is reported, as the log readers do.

use std::collections::BTreeMap;

/// A parameter file that does not parse.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("line {line}: {reason}: {text:?}")]
pub struct ParameterFileError {
    /// 1-based line number.
    pub line: usize,
    /// The line as read.
    pub text: String,
    /// What was wrong.
    pub reason: String,
}

/// The parameters of a parameter file, and notes on names given twice.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ParameterFile {
    /// Name to first value.
    pub parameters: BTreeMap<String, f64>,
    /// Human-readable notes (duplicate names).
    pub warnings: Vec<String>,
}

/// Parses the text of a `.params`, `.param` or `.parm` file.
pub fn parse_parameter_file(text: &str) -> Result<ParameterFile, ParameterFileError> {
    let mut file = ParameterFile::default();
    for (index, raw) in text.lines().enumerate() {
        let line = raw.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let error = |reason: &str| ParameterFileError {
            line: index + 1,
            text: raw.to_string(),
            reason: reason.to_string(),
        };
        let fields: Vec<&str> = line
            .split(|c: char| c == ',' || c.is_whitespace())
            .filter(|f| !f.is_empty())
            .collect();
        let (name, value) = match fields.as_slice() {
            [name, value] => (*name, *value),
            [vehicle, component, name, value, _type]
                if vehicle.parse::<u8>().is_ok() && component.parse::<u8>().is_ok() =>
            {
                (*name, *value)
            }
            _ => {
                return Err(error(
                    "expected `NAME,VALUE`, `NAME VALUE` or QGroundControl's `vehicle \
                     component NAME VALUE TYPE`",
                ));
            }
        };
        if !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return Err(error("a parameter name is letters, digits and `_`"));
        }
        let value: f64 = value
            .parse()
            .ok()
            .filter(|v: &f64| v.is_finite())
            .ok_or_else(|| error("the value is not a finite number"))?;
        if file.parameters.contains_key(name) {
            file.warnings.push(format!(
                "line {}: {name} given again; the first value is kept",
                index + 1
            ));
        } else {
            file.parameters.insert(name.to_string(), value);
        }
    }
    Ok(file)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn qgroundcontrol_mission_planner_and_mavproxy_lines_all_read() {
        let text = "# Onboard parameters for Vehicle 1\n#\n# Vehicle-Id Component-Id Name Value Type\n\
                    1\t1\tCA_ROTOR_COUNT\t8\t6\n1\t1\tCA_ROTOR0_KM\t-0.050000000745058060\t9\n\
                    FRAME_CLASS,4\nFRAME_TYPE 1   # X\n\nMOT_THST_HOVER\t0.35\n";
        let file = parse_parameter_file(text).unwrap();
        assert_eq!(file.parameters["CA_ROTOR_COUNT"], 8.0);
        assert!((file.parameters["CA_ROTOR0_KM"] + 0.05).abs() < 1e-9);
        assert_eq!(file.parameters["FRAME_CLASS"], 4.0);
        assert_eq!(file.parameters["FRAME_TYPE"], 1.0);
        assert_eq!(file.parameters["MOT_THST_HOVER"], 0.35);
        assert!(file.warnings.is_empty());
    }

    #[test]
    fn a_bad_line_names_its_number_and_a_repeat_keeps_the_first_value() {
        let err = parse_parameter_file("FRAME_CLASS,4\nFRAME_TYPE,x\n").unwrap_err();
        assert_eq!(err.line, 2);
        assert!(err.to_string().contains("not a finite number"));
        let err = parse_parameter_file("just some words here\n").unwrap_err();
        assert_eq!(err.line, 1);
        let file = parse_parameter_file("FRAME_CLASS,4\nFRAME_CLASS,3\n").unwrap();
        assert_eq!(file.parameters["FRAME_CLASS"], 4.0);
        assert_eq!(file.warnings.len(), 1);
    }
}
