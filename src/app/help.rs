//! Help inside the workbench: a quick start and one page per tab (what it
//! measures, the method and where it comes from, what the numbers mean).
//! The pages are matched on [`Tab`], so a new tab cannot ship without one.

use super::tab::Tab;

/// One help page.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct HelpPage {
    /// The page's title.
    pub title: &'static str,
    /// What the tab measures.
    pub measures: &'static str,
    /// The method and its reference.
    pub method: &'static str,
    /// What the numbers on screen mean.
    pub numbers: &'static str,
}

/// The two papers the methods come from, cited on the pages by short name.
pub const REFERENCES: &str = "[laser-cross paper]: industrial-robot end-effector pose \
repeatability measured with a laser-cross fixture (IGCF stripe centres, direction-cosine \
6-DoF model, CSF-PPSO-ESN compensation, ISO 9283 test).\n\
[drilling paper]: \"Vision-based target localization and online error correction for \
high-precision robotic drilling\" (circular targets, stereo calibration and triangulation, \
hand-eye AX = XB, online pose correction).\n\
ISO 9283:1998, Manipulating industrial robots — performance criteria and related test methods.";

/// What a new user does first.
pub const QUICK_START: &str = "1. The demo project opens on the virtual rig: every tab \
works without hardware.\n\
2. Laser cross: the cross in one camera image, its centre and tilt with 1σ.\n\
3. Repeatability: pick a robot and a meter, press \"Run on the virtual robot\"; every \
attained pose is saved into the project as it is measured.\n\
4. Project tree (left): click a run or calibration to open it again; the Project tab \
renames, annotates, deletes and restores records.\n\
5. File → Save as… (Ctrl+Shift+S) names the project file; exports go through the same \
dialog.\n\
Units: mm and degrees in files and on the command line; µm and arc-seconds (″) on \
screen where the values are small. Shortcuts: Ctrl+N new, Ctrl+O open, Ctrl+S save, \
Ctrl+Shift+S save as, F1 help for the current tab, Esc cancels the running job.";

/// The page for `tab`.
pub fn page(tab: Tab) -> HelpPage {
    match tab {
        Tab::LaserCross => HelpPage {
            title: "Laser cross",
            measures: "The centre (px) and tilt (deg) of the laser cross imaged on one \
                       screen, with their 1σ uncertainties.",
            method: "Each stripe is cut into sections across it; each section's centre is \
                     the intensity-weighted gray centroid with the saturation rule \
                     (IGCF, [laser-cross paper]); a Tukey bisquare line fit rejects \
                     speckle outliers; the cross centre is the lines' intersection and \
                     the tilt the horizontal line's angle.",
            numbers: "Centre x, y in pixels; tilt in degrees; ± values are 1σ from the \
                      fit residuals. Sections drawn red were down-weighted as outliers.",
        },
        Tab::Targets => HelpPage {
            title: "Targets",
            measures: "Centres of circular retro-reflective targets in one image, by five \
                       methods side by side.",
            method: "Gray centroid (eq. 13), Fitzgibbon direct ellipse fit (eq. 4–7), \
                     Heikkilä's corrected point, Ouellet's dual-ellipse line fit \
                     (eq. 8–10) and Pătrăucean's point-line fit (eq. 11–12), all \
                     [drilling paper] §2.",
            numbers: "Centres in pixels; on the virtual rig the error against the \
                      rendered truth, RMS in pixels per method.",
        },
        Tab::Repeatability => HelpPage {
            title: "Repeatability",
            measures: "ISO 9283 pose repeatability RP and RPa, RPb, RPc, pose accuracy AP \
                       and drift, at the five poses P1–P5 of the test cube.",
            method: "ISO 9283 clause 7: each pose approached from the same direction, 30 \
                     cycles; RP = l̄ + 3·S_l about the barycentre of the attained \
                     positions; RPa/b/c = ±3·S of the angles. The measuring system is the \
                     laser-cross fixture ([laser-cross paper]) or the virtual pose meter.",
            numbers: "RP in µm, RPa/b/c in arc-seconds, AP in mm; \"ref\" columns are the \
                      virtual robot's true scatter (a stored run has none). Drift is the \
                      trend over the run in µm.",
        },
        Tab::HandEye => HelpPage {
            title: "Hand-eye calibration",
            measures: "X, the target (or tool) in the robot's flange frame, and Y, the \
                       robot base in the measuring system's frame, from stations where \
                       both the robot and the measuring system report a pose.",
            method: "AX = XB solvers (Tsai–Lenz, Park–Martin, Horaud–Dornaika, \
                     Andreff, Daniilidis, Chou–Kamel, Lu–Chou) and AX = YB solvers (Li et \
                     al., Shah), and a refined robust least-squares solution over X and \
                     Y, [drilling paper] §4.3 eq. 16–19; e_m is that paper's mean \
                     relative-motion error.",
            numbers: "Translations in mm, rotations in degrees, ± values are 1σ from the \
                      solver's covariance; on the virtual rig the error against the \
                      cell's true X and Y.",
        },
        Tab::Stereo => HelpPage {
            title: "Stereo",
            measures: "Targets seen by both IR cameras, triangulated to 3-D points, and \
                       the stereo calibration with its parameter σ.",
            method: "Camera model with radial/tangential distortion, calibrated by DLT or \
                     Zhang and Levenberg–Marquardt; stereo matching by reprojection; \
                     linear triangulation refined in the image; rigid transforms by SVD \
                     ([drilling paper] §3.2–3.4).",
            numbers: "Image coordinates in px, points in mm; reprojection RMS in px; \
                      calibration parameters ± 1σ.",
        },
        Tab::LaserCrossRig => HelpPage {
            title: "Laser cross rig",
            measures: "The 6-DoF deviation of the end effector from its reference pose, \
                       from the crosses on three screens.",
            method: "Crosses located as in the Laser cross tab, mapped to screen \
                     millimetres by each screen's calibration (dot-grid image), and \
                     inverted exactly through the direction-cosine model \
                     ([laser-cross paper], \"Theoretical Foundation\").",
            numbers: "x, y, z in µm and a, b, c in arc-seconds, ± 1σ propagated from the \
                      image measurement.",
        },
        Tab::Camera => HelpPage {
            title: "Camera view",
            measures: "Any loaded or live image, with the overlays of the measurement \
                       that produced it.",
            method: "Zoom with the wheel, pan by dragging; the readout gives the pixel \
                     under the cursor and its gray value (8 or 16 bit).",
            numbers: "Pixel coordinates have their origin at the top-left pixel's centre.",
        },
        Tab::Project => HelpPage {
            title: "Project",
            measures: "What the project holds: its runs and calibrations (the record \
                       browser) and the metadata the certificates need.",
            method: "Records keep their id for good (certificates name it); a deleted \
                     record can be restored until the project is saved.",
            numbers: "Dates are ISO 8601; reference instruments carry their calibration \
                      date and certificate number for traceability.",
        },
    }
}

/// The help window's state: which page is shown (`None` = quick start).
#[derive(Debug, Default)]
pub struct HelpWindow {
    /// Whether it is open.
    pub open: bool,
    /// The page shown.
    pub page: Option<Tab>,
}

impl HelpWindow {
    /// Draws the window while it is open.
    pub fn show(&mut self, ctx: &egui::Context) {
        if !self.open {
            return;
        }
        let mut open = true;
        egui::Window::new("poselab help")
            .open(&mut open)
            .default_width(640.0)
            .default_height(420.0)
            .show(ctx, |ui| {
                ui.horizontal_top(|ui| {
                    ui.vertical(|ui| {
                        ui.selectable_value(&mut self.page, None, "Quick start");
                        for tab in Tab::ALL {
                            ui.selectable_value(&mut self.page, Some(tab), tab.title());
                        }
                    });
                    ui.separator();
                    ui.vertical(|ui| {
                        ui.set_max_width(460.0);
                        match self.page {
                            None => {
                                ui.heading("Quick start");
                                ui.label(QUICK_START);
                            }
                            Some(tab) => {
                                let p = page(tab);
                                ui.heading(p.title);
                                ui.strong("What it measures");
                                ui.label(p.measures);
                                ui.strong("Method");
                                ui.label(p.method);
                                ui.strong("The numbers");
                                ui.label(p.numbers);
                            }
                        }
                        ui.separator();
                        ui.small(REFERENCES);
                    });
                });
            });
        self.open = open;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_tab_has_a_full_page_with_its_own_title() {
        for tab in Tab::ALL {
            let p = page(tab);
            assert_eq!(p.title, tab.title());
            for text in [p.measures, p.method, p.numbers] {
                assert!(text.len() > 40, "{tab:?}: {text}");
                assert!(!text.contains("FORMATS.md") && !text.contains("seed 0"));
            }
        }
    }
}
