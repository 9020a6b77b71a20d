//! The built-in cases: scenes with the paper's defaults (1D), the CAA workshop's
//! pulse and its variants (2D), the Gaussian pulse in space (3D).

use super::schema::*;

/// Names of the built-in cases.
pub const CASES: [&str; 12] = [
    "pulse",
    "soft",
    "rigid",
    "absorbing",
    "bounce",
    "packet",
    "interface",
    "source",
    "pulse2d",
    "duct2d",
    "plane2d",
    "pulse3d",
];

/// A built-in case from the paper, or `None` for an unknown name.
///
/// `pulse` is section 4 / Table 1. `soft`, `rigid` and `absorbing` are section 5:
/// fluid from -10 m to the wall at 150 m, the part of the pulse left of -10 m
/// entering through an incident left end, snapshots at the times of figures 6-8.
/// `bounce` is a stress case: rigid walls at both ends, 20 crossings.
///
/// Beyond the paper (../shared/DESIGN.md "More scenes in 1D"): `packet`, the
/// dispersion test, a Gaussian-windowed sine of 2 m wavelength (50 points per
/// wavelength at the default dx) and four cycles at half maximum, travelling 51 m
/// between open ends. `interface`: that packet (two cycles) crossing from air-like
/// fluid (340 m/s, 1 kg/m^3) into a layer of twice the sound speed and density at
/// x = 50 m (Z2 / Z1 = 4: R = 0.6, T = 1.6, the transmitted packet twice as long),
/// until both halves are 12 m clear of the interface. `source`: the fluid at rest
/// and a harmonic source at the left end (1 Pa, 170 Hz: 2 m wavelength, started
/// over two periods), its wave 68 m into a 100 m pipe with an open right end.
///
/// In 2D (../shared/DESIGN.md "Two dimensions"; `case_2d`): `pulse2d`,
/// `duct2d` and `plane2d`.
pub fn case(name: &str) -> Option<Scene> {
    let wall = |kind: BoundaryKind, times: &[f64]| {
        let mut s = Scene {
            name: name.to_string(),
            ..Scene::default()
        };
        s.domain = Domain {
            x_min: -10.0,
            x_max: 150.0,
            ..Domain::default()
        };
        s.boundary.right = Boundary {
            kind,
            ..Boundary::default()
        };
        s.numerics.t_end = times.iter().copied().fold(0.0, f64::max);
        s.output.times = times.to_vec();
        s
    };
    Some(match name {
        "pulse" => Scene::default(),
        "pulse2d" | "duct2d" | "plane2d" => case_2d(name)?,
        "pulse3d" => case_3d(name),
        "soft" => wall(BoundaryKind::Soft, &[0.0, 0.2, 0.4, 0.5, 0.6, 0.8]),
        "rigid" => wall(BoundaryKind::Rigid, &[0.4, 0.8]),
        "absorbing" => wall(BoundaryKind::Absorbing, &[0.4, 0.45, 0.5, 0.6]),
        "bounce" => {
            // Stress: rigid walls at both ends of a 200 m pipe, the pulse crossing it
            // 20 times (11.76 s), snapshots every 5 crossings.
            let crossing = 200.0 / 340.0;
            let mut s = wall(
                BoundaryKind::Rigid,
                &[
                    5.0 * crossing,
                    10.0 * crossing,
                    15.0 * crossing,
                    20.0 * crossing,
                ],
            );
            s.domain = Domain {
                x_min: -100.0,
                x_max: 100.0,
                ..Domain::default()
            };
            s.boundary.left = Boundary {
                kind: BoundaryKind::Rigid,
                ..Boundary::default()
            };
            s
        }
        "packet" => {
            let mut s = Scene {
                name: name.to_string(),
                ..Scene::default()
            };
            s.domain = Domain {
                x_min: -20.0,
                x_max: 80.0,
                ..Domain::default()
            };
            // The shape's own defaults: 1 Pa, 2 m, 4 cycles.
            s.wave = Wave {
                kind: WaveKind::Packet,
                ..Wave::default()
            };
            s.numerics.t_end = 0.15;
            s.output.times = vec![0.05, 0.1, 0.15];
            s
        }
        "interface" => {
            let mut s = Scene {
                name: name.to_string(),
                ..Scene::default()
            };
            s.domain = Domain {
                x_min: 0.0,
                x_max: 100.0,
                ..Domain::default()
            };
            s.medium.layers = vec![Layer {
                x_start: 50.0,
                c0: 680.0,
                rho0: 2.0,
            }];
            s.wave = Wave {
                kind: WaveKind::Packet,
                amplitude: Some(1.0),
                wavelength: Some(2.0),
                cycles: Some(2.0),
                x0: 25.0,
                ..Wave::default()
            };
            s.numerics.t_end = 0.11;
            s.output.times = vec![0.0735, 0.11];
            s
        }
        "source" => {
            let mut s = Scene {
                name: name.to_string(),
                ..Scene::default()
            };
            s.domain = Domain {
                x_min: 0.0,
                x_max: 100.0,
                ..Domain::default()
            };
            s.wave = Wave {
                kind: WaveKind::None,
                ..Wave::default()
            };
            s.boundary.left = Boundary {
                kind: BoundaryKind::Source,
                signal: Some(Signal::default()),
                ..Boundary::default()
            };
            s.numerics.t_end = 0.2;
            s.output.times = vec![0.1, 0.2];
            s
        }
        _ => return None,
    })
}

/// The built-in 2D cases (../shared/DESIGN.md "Two dimensions"):
///
/// - `pulse2d`: the CAA workshop's Gaussian pulse (1 Pa, b = 2 m) at the centre
///   of [-25, 25]^2, absorbing sides, to t = 0.03 s: the front reaches 10 m, and
///   the field at the sides stays below 1e-15 of the amplitude, so it is the free
///   field throughout.
/// - `duct2d`: the same pulse off-centre (y0 = 1.5 m) in a duct 10 m wide, rigid
///   walls at y = -5 and 5 m and absorbing ends at x = -25 and 25 m that nothing
///   reaches by t_end: the exact solution is the sum of the wall images.
/// - `plane2d`: eq. 39 as a plane wave travelling at 30 degrees across
///   [-20, 20]^2, every side incident (its virtual rows carry the exact wave).
fn case_2d(name: &str) -> Option<Scene> {
    let side = |kind| Boundary {
        kind,
        ..Boundary::default()
    };
    let mut s = Scene {
        name: name.to_string(),
        ..Scene::default()
    };
    s.domain = Domain {
        x_min: -25.0,
        x_max: 25.0,
        dims: 2,
        y_min: Some(-25.0),
        y_max: Some(25.0),
        ..Domain::default()
    };
    s.wave = Wave {
        kind: WaveKind::Gaussian,
        amplitude: Some(1.0),
        half_width: Some(2.0),
        x0: 0.0,
        y0: Some(0.0),
        ..Wave::default()
    };
    s.numerics.dx = 0.1;
    s.numerics.cfl = 0.3;
    s.numerics.t_end = 0.03;
    s.output.times = vec![0.03];
    let absorbing = side(BoundaryKind::Absorbing);
    s.boundary.left = absorbing;
    s.boundary.right = absorbing;
    s.boundary.bottom = Some(absorbing);
    s.boundary.top = Some(absorbing);
    match name {
        "pulse2d" => {}
        "duct2d" => {
            s.domain.y_min = Some(-5.0);
            s.domain.y_max = Some(5.0);
            s.wave.y0 = Some(1.5);
            s.boundary.bottom = Some(side(BoundaryKind::Rigid));
            s.boundary.top = Some(side(BoundaryKind::Rigid));
        }
        "plane2d" => {
            s.domain = Domain {
                x_min: -20.0,
                x_max: 20.0,
                dims: 2,
                y_min: Some(-20.0),
                y_max: Some(20.0),
                ..Domain::default()
            };
            s.wave = Wave {
                direction_deg: Some(30.0),
                y0: Some(0.0),
                ..Wave::default()
            };
            s.numerics.dx = 0.2;
            s.numerics.t_end = 0.05;
            s.output.times = vec![0.05];
            let incident = side(BoundaryKind::Incident);
            s.boundary.left = incident;
            s.boundary.right = incident;
            s.boundary.bottom = Some(incident);
            s.boundary.top = Some(incident);
        }
        _ => return None,
    }
    Some(s)
}

/// `pulse3d` (../shared/DESIGN.md "Three dimensions"): the Gaussian pulse (1 Pa,
/// half width 2 m) at rest at the centre of the cube [-15, 15]^3 m, to t_end 0.01
/// s (3.4 m of travel). Its sides are rigid walls, but the pulse is below 1e-10
/// of its amplitude at them by t_end (11.6 m from the front), so the field is
/// the free field's to that level; the exact solution sums the images anyway.
fn case_3d(name: &str) -> Scene {
    // pulse2d's pulse, CFL and medium, one dimension up.
    let mut s = case_2d("pulse2d").expect("pulse2d is a case");
    s.name = name.to_string();
    s.domain = Domain {
        x_min: -15.0,
        x_max: 15.0,
        dims: 3,
        y_min: Some(-15.0),
        y_max: Some(15.0),
        z_min: Some(-15.0),
        z_max: Some(15.0),
    };
    s.wave.z0 = Some(0.0);
    s.numerics.dx = 0.25;
    s.numerics.t_end = 0.01;
    s.output.times = vec![0.01];
    let rigid = Boundary {
        kind: BoundaryKind::Rigid,
        ..Boundary::default()
    };
    s.boundary = Boundaries {
        left: rigid,
        right: rigid,
        bottom: Some(rigid),
        top: Some(rigid),
        back: Some(rigid),
        front: Some(rigid),
    };
    s
}
