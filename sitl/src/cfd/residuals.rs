//! What a simpleFoam log says about convergence: the last iteration and the initial residual
//! of each field in it (the numbers the bundled field's note records).

/// The last iteration of a log and the initial residuals solved in it, in log order.
#[derive(Debug, Clone, PartialEq)]
pub struct Convergence {
    pub iteration: usize,
    pub residuals: Vec<(String, f64)>,
    /// Whether simpleFoam reported reaching its residual controls.
    pub converged: bool,
}

/// Parse a simpleFoam log; `None` if it has no `Time = N` line.
pub fn parse_log(log: &str) -> Option<Convergence> {
    let mut last: Option<Convergence> = None;
    let mut converged = false;
    for line in log.lines() {
        let l = line.trim();
        if let Some(t) = l.strip_prefix("Time = ") {
            if let Ok(n) = t.trim().parse::<f64>() {
                last = Some(Convergence {
                    iteration: n as usize,
                    residuals: Vec::new(),
                    converged: false,
                });
            }
        } else if let (Some(c), Some(rest)) = (last.as_mut(), l.split("Solving for ").nth(1)) {
            // "smoothSolver:  Solving for Ux, Initial residual = 0.01, Final residual = ..."
            let mut parts = rest.split(',');
            let field = parts.next().unwrap_or("").trim().to_string();
            let initial = parts
                .next()
                .and_then(|p| p.split('=').nth(1))
                .and_then(|v| v.trim().parse::<f64>().ok());
            if let Some(r) = initial {
                // The first solve of a field in an iteration is the one its control uses.
                if !c.residuals.iter().any(|(f, _)| *f == field) {
                    c.residuals.push((field, r));
                }
            }
        } else if l.contains("reached convergence") || l.contains("solution converged") {
            converged = true;
        }
    }
    last.map(|mut c| {
        c.converged = converged;
        c
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_the_last_iteration() {
        let log = "Time = 1\n\nsmoothSolver:  Solving for Ux, Initial residual = 1, Final residual = 0.1, No Iterations 2\n\
                   Time = 2\n\nsmoothSolver:  Solving for Ux, Initial residual = 0.002, Final residual = 1e-4, No Iterations 1\n\
                   GAMG:  Solving for p, Initial residual = 0.0009, Final residual = 8e-5, No Iterations 3\n\
                   GAMG:  Solving for p, Initial residual = 0.0001, Final residual = 8e-6, No Iterations 3\n\
                   \nSIMPLE solution converged in 2 iterations\n\nsimpleFoam reached convergence\n";
        let c = parse_log(log).unwrap();
        assert_eq!(c.iteration, 2);
        assert_eq!(
            c.residuals,
            vec![("Ux".to_string(), 0.002), ("p".to_string(), 0.0009)]
        );
        assert!(parse_log("no iterations").is_none());
    }
}
