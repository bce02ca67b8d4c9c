//! n tasks stepped together: every task's run advances on its own Rayon thread, then their
//! cameras render through one renderer (one device), one task's view at a time (each task has
//! its own vehicles). A task whose episode ended is reset by the next step, which ignores its
//! action (gymnasium's "next step" autoreset).

use nalgebra::Vector2;
use rayon::prelude::*;
use skytrack_render::{AdapterChoice, Frame, Renderer};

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
    scratch: Vec<Frame>,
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
            scratch: Vec::new(),
        })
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

    /// Every task's agents' camera images now, task by task (empty when no image is observed).
    pub fn render_images(&mut self) -> Result<&[Frame], TaskError> {
        self.frames.clear();
        let Some(r) = &mut self.renderer else {
            return Ok(&self.frames);
        };
        for t in &self.tasks {
            let Some(views) = t.views() else { continue };
            r.render(&views, &t.moving_boxes(), &mut self.scratch)
                .map_err(TaskError::Render)?;
            self.frames.append(&mut self.scratch);
        }
        Ok(&self.frames)
    }
}
