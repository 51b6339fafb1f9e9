//! Capturing and streaming poses of the virtual rig: grabbing the three
//! cameras and the cross search run in jobs
//! ([`crate::workflows::lasercross_stream`]), the inverse
//! against the reference on the UI thread (well under a millisecond,
//! [`crate::workflows::lasercross_capture::measure_sample`]).

use std::sync::mpsc::{self, RecvTimeoutError};
use std::time::Duration;

use egui::Color32;

use super::views::{push_cross_overlays, to_display};
use super::{Frame, LaserCrossPanel, Stream, HISTORY_LEN};
use crate::pipeline::lasercross::ScreenId;
use crate::workflows::job::{Job, JobError, JobState};
use crate::workflows::lasercross_capture::measure_sample;
use crate::workflows::lasercross_stream::{capture_for_display, stream_visits};

impl LaserCrossPanel {
    /// Starts the capture of a reference and a first pose.
    pub fn start_capture(&mut self, notify: impl Fn() + Send + Sync + 'static) {
        let Some(rig) = self.rig.clone() else {
            return;
        };
        if self.is_busy() {
            return;
        }
        self.started = true;
        let options = self.options;
        let max_side = self.max_texture_side;
        let first = self.next_index;
        self.next_index += 2;
        self.capture = Some(Job::spawn("laser-cross capture", notify, move |ctx| {
            let mut cameras = rig.cameras();
            ctx.progress(0.0, "rendering and measuring the reference pose");
            let reference = capture_for_display(&rig, &mut cameras, &options, first, max_side)?;
            ctx.checkpoint()?;
            ctx.progress(0.5, "rendering and measuring the current pose");
            let current = capture_for_display(&rig, &mut cameras, &options, first + 1, max_side)?;
            Ok((reference, current))
        }));
    }

    /// Starts streaming visits of the trajectory until stopped.
    pub fn start_stream(&mut self, notify: impl Fn() + Send + Sync + 'static) {
        let Some(rig) = self.rig.clone() else {
            return;
        };
        if self.is_busy() || self.reference.is_none() {
            return;
        }
        let options = self.options;
        let max_side = self.max_texture_side;
        let first = self.next_index;
        let (tx, rx) = mpsc::channel();
        let job = Job::spawn("laser-cross stream", notify, move |ctx| {
            // A failed send means the panel is gone: nobody wants more frames.
            stream_visits(ctx, &rig, &options, first, max_side, |frame| {
                tx.send(frame).is_ok()
            })
        });
        self.stream = Some(Stream { job, frames: rx });
    }

    /// Stops the stream (the frame being rendered is dropped).
    pub fn stop_stream(&mut self) {
        if let Some(s) = self.stream.take() {
            s.job.cancel();
            // Frames that arrived are still measured.
            while let Ok(frame) = s.frames.try_recv() {
                self.apply_frame(frame);
            }
        }
    }

    /// Makes the latest frame the reference: later samples are deviations
    /// from it, and the plot starts again.
    pub fn set_reference(&mut self) {
        if let Some(frame) = self.latest_frame.clone() {
            self.reference = Some(frame.clone());
            self.history.clear();
            self.calibration_marks.clear();
            self.apply_frame(frame);
        }
    }

    /// Waits for the capture job and applies its result (for tests).
    pub fn finish_jobs_blocking(&mut self) {
        if let Some(job) = self.capture.take() {
            self.apply_capture(job.wait());
        }
    }

    /// Streams `n` samples, waiting for each, then stops (for tests).
    pub fn stream_blocking(&mut self, n: usize) {
        self.finish_jobs_blocking();
        self.start_stream(|| {});
        for _ in 0..n {
            let Some(stream) = &self.stream else {
                return;
            };
            match stream.frames.recv_timeout(Duration::from_secs(600)) {
                Ok(frame) => self.apply_frame(frame),
                Err(RecvTimeoutError::Timeout | RecvTimeoutError::Disconnected) => break,
            }
        }
        if let Some(s) = self.stream.take() {
            s.job.cancel();
            let _ = s.job.wait();
        }
    }

    fn apply_capture(&mut self, result: Result<(Frame, Frame), JobError>) {
        match result {
            Ok((reference, current)) => {
                self.reference = Some(reference);
                self.history.clear();
                self.calibration_marks.clear();
                self.apply_frame(current);
            }
            Err(JobError::Cancelled) => {}
            Err(e) => self.error = Some(e.to_string()),
        }
    }

    /// Measures a frame against the reference and shows it.
    pub(super) fn apply_frame(&mut self, frame: Frame) {
        self.next_index = self.next_index.max(frame.pose.index + 1);
        let (Some(rig), Some(reference)) = (&self.rig, &self.reference) else {
            return;
        };
        match measure_sample(rig.believed(), &reference.pose, &frame.pose, &self.options) {
            Ok(sample) => {
                self.history.push_back(sample.clone());
                while self.history.len() > HISTORY_LEN {
                    self.history.pop_front();
                }
                self.latest = Some(sample);
                self.error = None;
            }
            Err(e) => self.error = Some(e.to_string()),
        }
        for id in ScreenId::ALL {
            let i = id.index();
            let view = &mut self.views[i];
            let bin = frame.display_bin;
            view.set_image(frame.display[i].clone());
            view.overlays.items.clear();
            let reference_center = reference.pose.found.results[i].geometry;
            view.overlays.point(
                to_display(reference_center.center_x_px, bin),
                to_display(reference_center.center_y_px, bin),
                Color32::from_rgb(255, 150, 40),
            );
            push_cross_overlays(view, &frame.pose.found.results[i], bin);
        }
        self.latest_frame = Some(frame);
    }

    pub(super) fn poll_jobs(&mut self) {
        if let Some(job) = &mut self.capture {
            match job.poll() {
                JobState::Running(p) => self.capture_progress = (p.fraction, p.text),
                JobState::Finished(result) => {
                    self.capture = None;
                    self.apply_capture(result);
                }
                JobState::Done => self.capture = None,
            }
        }
        let mut frames = Vec::new();
        let mut ended = None;
        if let Some(stream) = &mut self.stream {
            while let Ok(frame) = stream.frames.try_recv() {
                frames.push(frame);
            }
            if let JobState::Finished(result) = stream.job.poll() {
                ended = Some(result);
            }
        }
        for frame in frames {
            self.apply_frame(frame);
        }
        if let Some(result) = ended {
            self.stream = None;
            if let Err(e) = result {
                if e != JobError::Cancelled {
                    self.error = Some(e.to_string());
                }
            }
        }
    }
}
