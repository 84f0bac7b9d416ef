//! The resynthesised face as motion data other tools open: the inverted commands replayed from rest and
//! the chosen skin nodes kept, as a [`Trajectory`] that the C3D and TRC writers take. The coordinates are
//! the model's frame (x to the talker's left, y up, z forward), in millimetres, one frame per inverted
//! frame at the study's rate (resampled to another rate when asked). With a talker's profile, its
//! corrective is added to the physics' nodes (as the evaluation and the page's playback add it).

use super::Study;
use crate::error::{CoreError, Result};
use crate::inversion::track::replay_nodes;
use crate::io::{Trajectory, Units};
use crate::link::{self, Manipulation, ModelRef, Stimulus, StimulusMeta, View};
use crate::physics::regions::{region_nodes, REGIONS};
use crate::preprocess::PrepareOptions;

/// Which skin nodes are exported.
#[derive(Debug, Clone, PartialEq)]
pub enum NodeChoice {
    /// The nodes matched to the recording's markers (tracked, then held out), under the markers' names.
    Markers,
    /// A point-light region (`lips`, `jaw`, `cheeks`, `brows`), each node named `N<id>`.
    Region(String),
    /// Every epidermal node, named `N<id>`.
    All,
}

impl NodeChoice {
    /// `markers`, `all` or a region's name.
    pub fn parse(s: &str) -> Result<NodeChoice> {
        match s {
            "markers" => Ok(NodeChoice::Markers),
            "all" => Ok(NodeChoice::All),
            r if REGIONS.contains(&r) => Ok(NodeChoice::Region(r.to_string())),
            other => Err(CoreError::arg(
                "nodes",
                format!("`{other}`: choose markers, all, or a region ({})", REGIONS.join(", ")),
            )),
        }
    }
}

impl Study {
    /// The stimulus link that replays the inversion's commands and jaw in the page (the fragment after
    /// `#`), with the preparation's manipulations `o` and the file's name `source` shown beside it; `None`
    /// when nothing is inverted or the model's muscles are not a set links know (a hand-made config's).
    /// A link replays on the default face or on the talker's (adapted) one.
    pub fn stimulus_link(&self, o: &PrepareOptions, source: &str) -> Result<Option<String>> {
        let cmds = self.commands();
        let Some(set) = self.model().config.muscle_set() else { return Ok(None) };
        if cmds.is_empty() {
            return Ok(None);
        }
        let jaw = &self.jaw()[..cmds.len()];
        let meta = StimulusMeta {
            model: ModelRef { id: link::MODEL_ID.into(), version: crate::MODEL_VERSION.into() },
            rate_hz: self.rate_hz(),
            muscles: set,
            face: self.model().config.adapt.clone(),
            profile: self.profile().cloned(),
            command_scale: 1.0,
            view: View { mode: "face".into(), ..View::default() },
            manipulation: Manipulation {
                amplitude: o.amplitude,
                time_scale: o.time_scale,
                frame_range: o.frame_range.map(|[a, b]| [a as f64, b as f64]),
                lowpass_hz: o.lowpass_hz,
                source: source.into(),
            },
        };
        // the translation's series only when the jaw translates (a hinge's links stay as they were)
        let shifts = jaw.iter().any(|p| p.shift() != [0.0; 2]);
        let stimulus = Stimulus {
            meta,
            commands: cmds.concat(),
            jaw: jaw.iter().map(|p| p.angle).collect(),
            jaw_shift: shifts.then(|| jaw.iter().flat_map(|p| [p.protrusion, p.lateral]).collect()),
            head: None,
        };
        link::encode(&stimulus).map(Some)
    }

    /// The chosen nodes and their names, refused when the choice holds none.
    fn export_nodes(&self, choice: &NodeChoice) -> Result<(Vec<u32>, Vec<String>)> {
        let m = self.model();
        let numbered = |nodes: Vec<u32>| {
            let names = nodes.iter().map(|v| format!("N{v}")).collect();
            (nodes, names)
        };
        let (nodes, names) = match choice {
            NodeChoice::Markers => {
                let pairs = self.tracked().iter().chain(self.held_out());
                pairs.map(|&(k, v)| (v, self.names()[k].clone())).unzip()
            }
            NodeChoice::Region(r) => {
                numbered(region_nodes(m, r).ok_or_else(|| CoreError::arg("nodes", format!("`{r}` is not a region")))?)
            }
            NodeChoice::All => numbered((0..m.ns as u32).collect()),
        };
        if nodes.is_empty() {
            let what = match choice {
                NodeChoice::Markers => "no marker is matched to a node of the face".to_string(),
                NodeChoice::Region(r) => format!("the region `{r}` has no node on this face"),
                NodeChoice::All => "the face has no skin node".to_string(),
            };
            return Err(CoreError::arg("nodes", format!("nothing to export: {what}")));
        }
        Ok((nodes, names))
    }

    /// The resynthesised positions of the chosen nodes (mm, the model's frame) for every inverted frame,
    /// at the study's rate or resampled to `rate_hz`. Refused before an inversion and for an empty choice.
    pub fn resynthesised(&self, choice: &NodeChoice, rate_hz: Option<f64>) -> Result<Trajectory> {
        let commands = self.commands();
        if commands.is_empty() {
            return Err(CoreError::arg("export", "nothing to export: no frame is inverted yet"));
        }
        let (nodes, names) = self.export_nodes(choice)?;
        let m = self.model();
        let mut frames = replay_nodes(m, &m.rest_state(), commands, self.jaw(), &nodes)?;
        // a profile's corrective, as the evaluation and the page's playback add it
        if let Some(field) = self.corrective() {
            for (k, points) in frames.iter_mut().enumerate() {
                let x = crate::calibrate::corrective::features(&commands[k], self.jaw()[k]);
                for (p, &v) in points.iter_mut().zip(&nodes) {
                    *p += field.at(v as usize, &x);
                }
            }
        }
        let data: Vec<f64> = frames.iter().flatten().flat_map(|p| (*p * 1000.0).to_array()).collect();
        let t = Trajectory {
            names,
            rate_hz: self.rate_hz(),
            units: Units::Mm,
            data,
            warnings: Vec::new(),
            not_markers: Vec::new(),
        };
        match rate_hz {
            Some(r) if !(r.is_finite() && r > 0.0) => {
                Err(CoreError::arg("rate_hz", format!("{r} Hz: the export's rate must be positive")))
            }
            Some(r) if (r - t.rate_hz).abs() > 1e-9 => Ok(crate::preprocess::signal::resample(&t, r, 1.0)),
            _ => Ok(t),
        }
    }
}
