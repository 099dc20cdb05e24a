//! `[pose]`: how distance and bearing are computed (the geometric pose, or the thesis'
//! calibrated models with their constants). The ranges are the pose crate's own rules.

use follower_pose::{BearingTable, PoseModel, ThesisModel};
use serde::Deserialize;

use super::reader::Section;

/// `pose.model`.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(rename_all = "lowercase")]
enum ModelName {
    Geometric,
    Thesis,
}

/// Reads `[pose]`. The thesis' constants may stay in the file while the geometric model is
/// used; they are checked either way.
pub(super) fn read(s: &mut Section<'_>) -> PoseModel {
    let model: Option<ModelName> = s.value("model");
    let k = s.value::<f64>("k_px_m");
    let table = s
        .value::<Vec<[f64; 2]>>("bearing_table")
        .and_then(|points| BearingTable::new(points).map_err(|e| s.push([e])).ok());
    match model {
        None | Some(ModelName::Geometric) => PoseModel::Geometric,
        Some(ModelName::Thesis) => {
            let Some(k_px_m) = k else {
                s.issue(
                    "k_px_m",
                    "is required with model = \"thesis\" (D = k / d, pixel-metres; \
                     `follower calibrate thesis` measures it)",
                );
                return PoseModel::Geometric;
            };
            let thesis = ThesisModel {
                k_px_m,
                bearing_table: table,
            };
            match thesis.validate() {
                Ok(()) => PoseModel::Thesis(thesis),
                Err(e) => {
                    s.push([e]);
                    PoseModel::Geometric
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use follower_pose::PoseModel;

    use crate::config::tests::keys;
    use crate::config::Config;

    #[test]
    fn the_thesis_model() {
        let c = Config::parse(
            "[pose]\nmodel = \"thesis\"\nk_px_m = 21.77\n\
             bearing_table = [[100.0, 9.5], [-100.0, -9.0], [0.0, 0.0]]\n",
            "t",
        )
        .unwrap();
        let PoseModel::Thesis(t) = &c.pose else {
            panic!("thesis model expected, got {:?}", c.pose);
        };
        assert_eq!(t.k_px_m, 21.77);
        assert_eq!(t.bearing_table.as_ref().unwrap().bearing_deg(50.0), 4.75);
        // Geometric is the default, and the calibrated constants may stay in the file.
        let c = Config::parse("[pose]\nk_px_m = 20.0\n", "t").unwrap();
        assert_eq!(c.pose, PoseModel::Geometric);
    }

    #[test]
    fn pose_problems_name_their_key() {
        assert_eq!(keys("[pose]\nmodel = \"thesis\"\n"), ["pose.k_px_m"]);
        assert_eq!(
            keys("[pose]\nmodel = \"thesis\"\nk_px_m = -3\n"),
            ["pose.k_px_m"]
        );
        assert_eq!(
            keys("[pose]\nbearing_table = [[1.0, 2.0]]\n"),
            ["pose.bearing_table"]
        );
        assert_eq!(
            keys("[pose]\nbearing_table = [[1.0, 2.0], [1.0, 3.0]]\n"),
            ["pose.bearing_table"]
        );
        assert_eq!(keys("[pose]\nmodel = \"magic\"\n"), ["pose.model"]);
        assert_eq!(keys("[pose]\nk = 1\n"), ["pose.k"]);
    }
}
