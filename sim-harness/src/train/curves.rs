//! Learning curves from a training log (`log.csv` of `marc train`), as one PNG like the paper's
//! Fig. 4: the mean episode return per agent, and the pick-up and placement rates per arm, over
//! environment steps.

use marc_controller::task::AgentRole;

use crate::render::curves::{Legend, Panel, Series, line_charts};
use crate::render::{Image, Rgb};

/// Colours per agent (left, right, wheels) and a lighter one for the placement rates.
const COLORS: [Rgb; 3] = [Rgb(31, 119, 180), Rgb(214, 39, 40), Rgb(44, 160, 44)];
const LIGHT: [Rgb; 2] = [Rgb(140, 190, 230), Rgb(240, 150, 150)];

/// The two charts for `agents` (the task's roles, in bundle order) from the text of a log,
/// 900 × 720 px. A line that is not a data row of the expected columns is an error naming it.
pub fn learning_curves(log: &str, agents: &[AgentRole]) -> Result<Image, String> {
    let mut rows: Vec<[f64; 11]> = Vec::new();
    for (n, line) in log.lines().enumerate().skip(1) {
        if line.trim().is_empty() {
            continue;
        }
        let fields: Vec<f64> = line
            .split(',')
            .map(|f| f.trim().parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|e| format!("log line {}: {e} in {line:?}", n + 1))?;
        let row: [f64; 11] = fields
            .get(..11)
            .and_then(|f| f.try_into().ok())
            .ok_or_else(|| format!("log line {}: {} columns, expected at least 11", n + 1, fields.len()))?;
        rows.push(row);
    }
    if rows.is_empty() {
        return Err("the log has no data rows".into());
    }
    // Columns: update, env_steps, wall_s, episodes, return_0..2, pick L/R, place L/R.
    let column = |c: usize| rows.iter().map(|r| (r[1], r[c])).collect::<Vec<_>>();
    let returns: Vec<Series> = agents
        .iter()
        .enumerate()
        .take(3)
        .map(|(k, role)| Series { label: role.to_string(), color: COLORS[k], points: column(4 + k) })
        .collect();
    let mut rates = Vec::new();
    for arm in 0..2 {
        let name = if arm == 0 { "left" } else { "right" };
        rates.push(Series { label: format!("pick-up {name}"), color: COLORS[arm], points: column(7 + arm) });
        rates.push(Series { label: format!("placement {name}"), color: LIGHT[arm], points: column(9 + arm) });
    }
    let steps = "environment steps".to_string();
    let panels = [
        Panel {
            title: "mean episode return per agent".into(),
            x_label: steps.clone(),
            y_label: "return".into(),
            y_range: None,
            legend: Legend::LowerRight,
            series: returns,
        },
        Panel {
            title: "pick-up and placement rate per arm (training)".into(),
            x_label: steps,
            y_label: "rate".into(),
            y_range: Some((0.0, 1.0)),
            legend: Legend::UpperLeft,
            series: rates,
        },
    ];
    line_charts(&panels, 900, 360).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_log_becomes_two_charts_and_a_bad_line_is_named() {
        let log = "update,env_steps,wall_s,episodes,return_0,return_1,return_2,pick_left,pick_right,place_left,place_right,policy_loss,value_loss,entropy\n\
                   1,2000,0.3,80,-4.3,-4.6,0,0,0,0,0,-0.02,1.3,6.4\n\
                   2,4000,0.6,80,-2.0,-1.0,0,0.5,0.4,0.1,0.2,-0.02,1.1,6.3\n";
        let image = learning_curves(log, &[AgentRole::LeftArm, AgentRole::RightArm]).expect("chart");
        assert_eq!((image.width, image.height), (900, 720));
        let bad = format!("{log}3,6000,x,80\n");
        let e = learning_curves(&bad, &[AgentRole::LeftArm]).expect_err("refused");
        assert!(e.contains("log line 4"), "{e}");
        assert!(learning_curves("header only\n", &[]).is_err());
    }
}
