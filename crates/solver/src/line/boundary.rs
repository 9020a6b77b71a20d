//! The hybrid meshfree-FDTD boundary treatment (paper section 3).
//!
//! Each end of the domain has a boundary particle (the end fluid particle, updated
//! by the meshfree operator like any other) and `K` layers of virtual particles
//! beyond it, `K` being the half bandwidth of the operator, so that every fluid
//! particle has a full support. Virtual particles are never updated by the meshfree
//! method: after every update of p (or v) the end's rule sets them.
//!
//! Rules, per kind and variant (`scene::BoundaryVariant`):
//! - `incident/mur` (default): the scene's free wave plus the scattered part
//!   (total minus free wave at the boundary particle) carried outwards by
//!   first-order Mur (eq. 38), so that waves coming back to an open end leave it.
//! - `incident/exact`: the free wave only.
//! - `absorbing/mur`: eq. 38 on p and on v, layer by layer outwards.
//! - `soft/image` (default): odd image of p, even image of v about the wall.
//! - `rigid/image` (default): even image of p, odd image of v about the wall.
//! - `soft/literal`: eq. 31 (p = 0 on every layer) and eq. 33 (v advanced by the
//!   FDTD momentum equation, p beyond the last layer taken as 0).
//! - `rigid/literal`: eq. 36 (p = p of the boundary particle on every layer, v = 0).
//! - `source/image`: the boundary particle's p is the end's signal; the virtual
//!   particles carry the wave it launches plus the soft-wall images of the rest
//!   (total minus launched wave: odd in p, even in v), so what comes back to a
//!   source is reflected as by a soft wall, as its exact solution has it.
//!
//! Measured against the exact solutions (README.md, "Boundaries"), the images stay
//! on the free-propagation error line while the literal readings add error at the
//! wall; that is why the images are the defaults.

use crate::exact::{Free, FreeWave};
use crate::scene::{Boundary, BoundaryKind, BoundaryVariant, ValidScene};

/// Which end.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Side {
    Left,
    Right,
}

/// Time level of a field: p lives at whole steps, v at half steps (staggered), or
/// both at whole steps (Liu's predictor form); the rules only need the time.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Field {
    P,
    V,
}

/// Which update the end rules follow (see [`End::apply_at`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Stage {
    /// The initial state, t = 0.
    Initial,
    /// The first update of a field, half a step from its initial level.
    HalfStep,
    /// Any other update.
    Step,
}

/// One end of the domain with the state its rule keeps between steps.
#[derive(Debug, Clone)]
pub(crate) struct End {
    side: Side,
    kind: BoundaryKind,
    variant: BoundaryVariant,
    /// Index of the boundary particle in the particle array.
    b: usize,
    /// Number of virtual layers.
    layers: usize,
    /// Position of the wall (the domain end), m.
    wall: f64,
    /// Mur: (c dt - dx) / (c dt + dx).
    mur: f64,
    /// Mur over half a step (the staggered start's v): (c dt/2 - dx) / (c dt/2 + dx).
    mur_half: f64,
    /// Literal soft: dt / (2 rho0 dx), for eq. 33.
    fdtd: f64,
    /// Mur: previous time level of the (scattered) field at the boundary particle
    /// and each layer, for p and for v.
    prev_p: Vec<f64>,
    prev_v: Vec<f64>,
    /// Source: the wave it launches.
    launch: Option<FreeWave>,
    /// Incident: whether the free wave may be taken as zero while it is beyond
    /// its shape's reach over the end's particles (`numerics.skip.active_region`,
    /// the same quiet: the pulse's envelope is then below 1e-40 of its peak, 2e-22
    /// for the shapes other than the modulated Gaussian). Spares the end the
    /// cosines and exponentials of the exact wave every step (BENCHMARKS.md).
    quiet_skip: bool,
}

impl End {
    pub(crate) fn new(
        side: Side,
        spec: &Boundary,
        scene: &ValidScene,
        b: usize,
        layers: usize,
    ) -> Self {
        let s = scene.scene();
        let (dx, dt) = (scene.dx(), scene.dt());
        // The spacing run divides the domain, so the boundary particles sit on the
        // walls where the scene (and its exact solution) puts them.
        let wall = match side {
            Side::Left => s.domain.x_min,
            Side::Right => s.domain.x_max,
        };
        // An end takes the properties of the layer it is in (medium.c0 and rho0
        // without layers).
        let (c0, rho0) = s.medium.at(wall);
        let variant = ValidScene::variant(spec);
        let mur_state = matches!(variant, BoundaryVariant::Mur);
        Self {
            side,
            kind: spec.kind,
            variant,
            b,
            layers,
            wall,
            mur: (c0 * dt - dx) / (c0 * dt + dx),
            mur_half: (0.5 * c0 * dt - dx) / (0.5 * c0 * dt + dx),
            fdtd: dt / (2.0 * rho0 * dx),
            prev_p: if mur_state {
                vec![0.0; layers + 1]
            } else {
                Vec::new()
            },
            prev_v: if mur_state {
                vec![0.0; layers + 1]
            } else {
                Vec::new()
            },
            launch: crate::exact::launched(s, side == Side::Left),
            quiet_skip: s.numerics.skip.resolve().active_region,
        }
    }

    /// A `pml` end (`Some(at)`, the outer edge of its layer): a rigid wall by
    /// images at `at` that closes the layer.
    pub(crate) fn closing(mut self, at: Option<f64>) -> Self {
        if let Some(at) = at {
            self.kind = BoundaryKind::Rigid;
            self.variant = BoundaryVariant::Image;
            self.wall = at;
            self.prev_p = Vec::new();
            self.prev_v = Vec::new();
            self.launch = None;
        }
        self
    }

    /// Whether the end drives the fluid (a source): its boundary particle is
    /// never quiet.
    pub(crate) fn drives(&self) -> bool {
        self.launch.is_some()
    }

    /// Index of the boundary particle.
    pub(crate) fn index(&self) -> usize {
        self.b
    }

    /// A source: its boundary particle's p set to the signal at `t`.
    pub(crate) fn drive(&self, p: &mut [f64], x: &[f64], t: f64) {
        if let Some(g) = &self.launch {
            p[self.b] = g.p(x[self.b], t);
        }
    }

    /// Index of virtual layer `k` (1 = next to the boundary particle).
    #[inline]
    fn virt(&self, k: usize) -> usize {
        match self.side {
            Side::Left => self.b - k,
            Side::Right => self.b + k,
        }
    }

    /// Index of the fluid particle `k` places inside the boundary particle.
    #[inline]
    fn inner(&self, k: usize) -> usize {
        match self.side {
            Side::Left => self.b + k,
            Side::Right => self.b - k,
        }
    }

    /// Whether this end mirrors positions (images about the wall).
    pub(crate) fn mirrors(&self) -> bool {
        self.variant == BoundaryVariant::Image
    }

    /// Virtual positions on a regular continuation of the lattice.
    pub(crate) fn place_lattice(&self, x: &mut [f64], dx: f64) {
        for k in 1..=self.layers {
            let off = k as f64 * dx;
            x[self.virt(k)] = match self.side {
                Side::Left => self.wall - off,
                Side::Right => self.wall + off,
            };
        }
    }

    /// Image ends: virtual positions mirror the fluid positions about the wall.
    pub(crate) fn mirror_positions(&self, x: &mut [f64]) {
        for k in 1..=self.layers {
            x[self.virt(k)] = 2.0 * self.wall - x[self.inner(k)];
        }
    }

    /// Sets the virtual particles of `field` at time `t` as `stage` asks:
    /// - `Initial` (t = 0): the rules that follow the fluid (images, literal walls,
    ///   the exact wave) apply as at any step; a Mur end keeps the initial field its
    ///   virtual particles were given (the scene's initial condition, which extends
    ///   beyond the end) and starts its history from it, since eq. 38 extrapolates
    ///   from a previous level that at t = 0 does not exist; the literal soft wall's
    ///   v is advanced by eq. 33 from its own previous value, not set;
    /// - `HalfStep` (the staggered start's v, half a step from its initial level):
    ///   Mur over dt/2, the rest as at any step;
    /// - `Step`: [`Self::apply`].
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn apply_at(
        &mut self,
        stage: Stage,
        field: Field,
        f: &mut [f64],
        p: Option<&[f64]>,
        x: &[f64],
        t: f64,
        wave: &Free,
    ) {
        let mur = self.variant == BoundaryVariant::Mur;
        match stage {
            Stage::Initial if mur => self.start(field, f, x, t, wave),
            Stage::Initial
                if self.kind == BoundaryKind::Soft
                    && self.variant == BoundaryVariant::Literal
                    && field == Field::V => {}
            Stage::HalfStep if mur => {
                let coef = self.mur_half;
                self.mur_with(coef, field, f, x, t, wave);
            }
            _ => self.apply(field, f, p, x, t, wave),
        }
    }

    /// Starts the Mur history from the current state of the boundary particle and
    /// the virtual layers.
    fn start(&mut self, field: Field, f: &[f64], x: &[f64], t: f64, wave: &Free) {
        let incoming = self.kind == BoundaryKind::Incident;
        let vals: Vec<f64> = (0..=self.layers)
            .map(|k| {
                let i = if k == 0 { self.b } else { self.virt(k) };
                f[i] - if incoming {
                    free(wave, field, x[i], t)
                } else {
                    0.0
                }
            })
            .collect();
        match field {
            Field::P => self.prev_p = vals,
            Field::V => self.prev_v = vals,
        }
    }

    /// Sets the virtual particles of `field` at time `t`, the boundary particle and
    /// every fluid particle already holding their values at `t`. For the literal soft
    /// wall's v, `p` must hold the pressure half a step earlier (eq. 33).
    pub(crate) fn apply(
        &mut self,
        field: Field,
        f: &mut [f64],
        p: Option<&[f64]>,
        x: &[f64],
        t: f64,
        wave: &Free,
    ) {
        use BoundaryKind::*;
        use BoundaryVariant::*;
        match (self.kind, self.variant, field) {
            (Soft, Image, Field::P) | (Rigid, Image, Field::V) => {
                for k in 1..=self.layers {
                    f[self.virt(k)] = -f[self.inner(k)];
                }
            }
            (Soft, Image, Field::V) | (Rigid, Image, Field::P) => {
                for k in 1..=self.layers {
                    f[self.virt(k)] = f[self.inner(k)];
                }
            }
            (Soft, Literal, Field::P) | (Rigid, Literal, Field::V) => {
                for k in 1..=self.layers {
                    f[self.virt(k)] = 0.0;
                }
            }
            (Rigid, Literal, Field::P) => {
                for k in 1..=self.layers {
                    f[self.virt(k)] = f[self.b];
                }
            }
            (Soft, Literal, Field::V) => {
                let p = p.expect("literal soft v needs p");
                // eq. 33 in the array's own orientation: a central difference in x.
                for k in 1..=self.layers {
                    let j = self.virt(k);
                    let outer = if k == self.layers {
                        0.0
                    } else {
                        p[self.virt(k + 1)]
                    };
                    let (right, left) = match self.side {
                        Side::Right => (outer, p[j - 1]),
                        Side::Left => (p[j + 1], outer),
                    };
                    f[j] -= self.fdtd * (right - left);
                }
            }
            (Source, Image, field) => {
                let g = self.launch.as_ref().expect("a source end has its wave");
                let launched = |i: usize| free_wave(g, field, x[i], t);
                // The rest (total minus launched) is imaged as by a soft wall.
                let odd = if field == Field::P {
                    f[self.b] = launched(self.b);
                    -1.0
                } else {
                    1.0
                };
                for k in 1..=self.layers {
                    let (i, j) = (self.inner(k), self.virt(k));
                    f[j] = launched(j) + odd * (f[i] - launched(i));
                }
            }
            (Incident, Exact, _) => {
                for k in 1..=self.layers {
                    let j = self.virt(k);
                    f[j] = free(wave, field, x[j], t);
                }
            }
            (Incident | Absorbing, Mur, _) => {
                let coef = self.mur;
                self.mur_with(coef, field, f, x, t, wave)
            }
            (kind, variant, _) => unreachable!("validation rejects {kind:?}/{variant:?}"),
        }
    }

    /// eq. 38 with coefficient `coef`, cascaded outwards: layer k from layer k-1, on
    /// the scattered field.
    fn mur_with(&mut self, coef: f64, field: Field, f: &mut [f64], x: &[f64], t: f64, wave: &Free) {
        let (outer, b) = (x[self.virt(self.layers)], x[self.b]);
        let incoming = self.kind == BoundaryKind::Incident
            && !(self.quiet_skip && wave.quiet_over(outer.min(b), outer.max(b), t));
        let prev = match field {
            Field::P => &mut self.prev_p,
            Field::V => &mut self.prev_v,
        };
        let inc = |i: usize| {
            if incoming {
                free(wave, field, x[i], t)
            } else {
                0.0
            }
        };
        let mut inner_now = f[self.b] - inc(self.b);
        let mut inner_prev = prev[0];
        prev[0] = inner_now;
        #[allow(clippy::needless_range_loop)] // k indexes both the layer and its history
        for k in 1..=self.layers {
            let j = match self.side {
                Side::Left => self.b - k,
                Side::Right => self.b + k,
            };
            let now = inner_prev + coef * (inner_now - prev[k]);
            inner_prev = prev[k];
            prev[k] = now;
            inner_now = now;
            f[j] = now + inc(j);
        }
    }
}

#[inline]
fn free_wave(wave: &FreeWave, field: Field, x: f64, t: f64) -> f64 {
    match field {
        Field::P => wave.p(x, t),
        Field::V => wave.v(x, t),
    }
}

#[inline]
fn free(wave: &Free, field: Field, x: f64, t: f64) -> f64 {
    match field {
        Field::P => wave.p(x, t),
        Field::V => wave.v(x, t),
    }
}
