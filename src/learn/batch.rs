//! n tasks stepped together: every task's run advances on its own Rayon thread, then their
//! cameras render through one renderer (one device), in one submission where the look allows
//! (each task's cameras see only its own vehicles). A task whose episode ended is reset by the next step, which ignores its
//! action (gymnasium's "next step" autoreset).

use nalgebra::Vector2;
use rayon::prelude::*;
use skytrack_render::{AdapterChoice, BoxInstance, CameraView, Frame, Renderer};

use super::spec::{TaskError, TaskSpec};
use super::task::{AgentInfo, AgentObservation, AgentStep, Task};
use crate::run::RunInput;

/// What one task did in a batch step.
#[derive(Debug, Clone, PartialEq)]
pub enum BatchOutcome {
    /// It stepped: each agent's result.
    Stepped(Vec<AgentStep>),
    /// Its episode had ended, so it was reset: each agent's first observation.
    Reset(Vec<(AgentObservation, AgentInfo)>),
}

/// n tasks over one input, stepped together.
pub struct TaskBatch {
    tasks: Vec<Task>,
    renderer: Option<Renderer>,
    frames: Vec<Frame>,
    tiled: bool,
}

impl TaskBatch {
    /// `n` tasks over `input` (n ≥ 1), sharing one renderer when images are observed.
    pub fn new(
        n: usize,
        input: &RunInput,
        spec: &TaskSpec,
        adapter: &AdapterChoice,
    ) -> Result<Self, TaskError> {
        let tasks = (0..n.max(1))
            .into_par_iter()
            .map(|_| Task::new(input.clone(), spec.clone(), adapter.clone()))
            .collect::<Result<Vec<_>, _>>()?;
        let renderer = match tasks.first() {
            Some(t) if spec.observe.image() => t.renderer()?,
            _ => None,
        };
        Ok(Self {
            tasks,
            renderer,
            frames: Vec::new(),
            tiled: false,
        })
    }

    /// Renders the cameras in the tiles of one pass (`Renderer::render_tiled`): faster on a CPU
    /// rasteriser, each image equal to the task's own but for pixels on an edge.
    pub fn with_tiled_images(mut self, tiled: bool) -> Self {
        self.tiled = tiled;
        self
    }

    /// The tasks.
    pub fn tasks(&self) -> &[Task] {
        &self.tasks
    }

    /// Resets every task, task i with `seeds[i]` (missing or `None`: its next seed).
    pub fn reset(
        &mut self,
        seeds: &[Option<u64>],
    ) -> Result<Vec<Vec<(AgentObservation, AgentInfo)>>, TaskError> {
        self.tasks
            .par_iter_mut()
            .enumerate()
            .map(|(i, t)| t.reset(seeds.get(i).copied().flatten()))
            .collect()
    }

    /// One step of every task: task i flies `actions[i]` (one per agent), or is reset if its
    /// episode had ended.
    pub fn step(&mut self, actions: &[Vec<Vector2<f64>>]) -> Result<Vec<BatchOutcome>, TaskError> {
        if actions.len() != self.tasks.len() {
            return Err(TaskError::ActionCount {
                expected: self.tasks.len(),
                got: actions.len(),
            });
        }
        self.tasks
            .par_iter_mut()
            .zip(actions)
            .map(|(t, a)| {
                Ok(if t.ended() {
                    BatchOutcome::Reset(t.reset(None)?)
                } else {
                    BatchOutcome::Stepped(t.step(a)?)
                })
            })
            .collect()
    }

    /// Every task's agents' camera images now, task by task (empty when no image is observed):
    /// all of them in one submission to the one renderer (`Renderer::render_scenes`), or in one
    /// pass with tiled images.
    pub fn render_images(&mut self) -> Result<&[Frame], TaskError> {
        let Some(r) = &mut self.renderer else {
            self.frames.clear();
            return Ok(&self.frames);
        };
        let scenes: Vec<(Vec<CameraView>, Vec<BoxInstance>)> = self
            .tasks
            .iter()
            .filter_map(|t| Some((t.views()?, t.moving_boxes())))
            .collect();
        let borrowed: Vec<(&[CameraView], &[BoxInstance])> = scenes
            .iter()
            .map(|(c, d)| (c.as_slice(), d.as_slice()))
            .collect();
        if self.tiled {
            r.render_tiled(&borrowed, &mut self.frames)
        } else {
            r.render_scenes(&borrowed, &mut self.frames)
        }
        .map_err(TaskError::Render)?;
        Ok(&self.frames)
    }
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use super::*;
    use crate::scenario::analytic::{AnalyticSetup, AnalyticSpec};

    #[test]
    fn each_task_of_a_batch_is_the_task_alone_with_its_seed() {
        let spec = AnalyticSpec {
            duration_s: 20.0,
            noise_var_m2: 2.0,
            ..AnalyticSpec::default()
        };
        let input = RunInput::Analytic(Arc::new(AnalyticSetup::try_from(spec).unwrap()));
        let task_spec = TaskSpec::default();
        let adapter = AdapterChoice::default();
        let mut batch = TaskBatch::new(3, &input, &task_spec, &adapter).unwrap();
        let seeds = [Some(4), Some(5), Some(6)];
        batch.reset(&seeds).unwrap();
        let mut alone: Vec<Task> = seeds
            .iter()
            .map(|&s| {
                let mut t = Task::new(input.clone(), task_spec.clone(), adapter.clone()).unwrap();
                t.reset(s).unwrap();
                t
            })
            .collect();
        for k in 0..40 {
            let actions: Vec<Vec<Vector2<f64>>> = (0..3)
                .map(|i| vec![Vector2::new((k + i) as f64 * 0.3, -(k as f64) * 0.1).map(f64::sin)])
                .collect();
            let got = batch.step(&actions).unwrap();
            for ((t, a), g) in alone.iter_mut().zip(&actions).zip(got) {
                let want = if t.ended() {
                    BatchOutcome::Reset(t.reset(None).unwrap())
                } else {
                    BatchOutcome::Stepped(t.step(a).unwrap())
                };
                assert_eq!(g, want, "step {k}");
            }
        }
    }
}
