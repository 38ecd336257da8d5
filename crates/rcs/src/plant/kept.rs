//! A plant kept alive by a thread between its start-up and the loop's first tick.
//!
//! A CAN plant arms the valve nodes' own command timeout when it starts them (1016h, 150 ms
//! by default); after that the nodes must hear the manager's heartbeat (and SYNC, for their
//! sensor PDOs) without a gap, or they time out, act on 6443h/6444h and leave operational.
//! The RCS sets up its key, socket and run log and measures its loop baseline after the
//! plant is started, so [`Kept`] runs the plant's keep-alive step every loop period on a
//! thread of its own until the loop calls [`Plant::take_over`] (right before its first
//! tick). From then on the plant is the loop's alone again: no lock, no thread.
//!
//! Dropping a `Kept` whose keeper still runs (a set-up error after the plant started)
//! stops the keeper: the nodes then time out as they do when the RCS dies.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};
use std::thread::JoinHandle;

use super::{IoTotals, MAX_NODES, NodeIo, Plant, PlantFault, Reading};
use crate::timing::{Clock, MonotonicClock};

/// One keep-alive step of the plant: let `dt_s` pass and send what keeps it alive.
pub type KeepAliveStep<P> = fn(&mut P, f64);

struct Keeper<P> {
    shared: Arc<Mutex<Option<P>>>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl<P> Keeper<P> {
    /// Stops the thread (it finishes its current step) and takes the plant back.
    fn finish(&mut self) -> Option<P> {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
        self.shared
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .take()
    }
}

impl<P> Drop for Keeper<P> {
    fn drop(&mut self) {
        let _ = self.finish();
    }
}

/// A plant whose keep-alive step runs on a thread until [`Plant::take_over`].
pub struct Kept<P> {
    own: Option<P>,
    keeper: Option<Keeper<P>>,
    steps: Arc<std::sync::atomic::AtomicU64>,
}

impl<P> std::fmt::Debug for Kept<P> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Kept")
            .field("kept", &self.keeper.is_some())
            .field("steps", &self.keep_alive_steps())
            .finish_non_exhaustive()
    }
}

impl<P: Plant + Send + 'static> Kept<P> {
    /// Starts a thread that calls `step(plant, dt)` every `period_ns` (dt: the real time
    /// since the previous step) until [`Plant::take_over`].
    ///
    /// # Errors
    /// The thread could not be spawned (the plant is handed back).
    pub fn start(plant: P, period_ns: u64, step: KeepAliveStep<P>) -> Result<Self, (P, String)> {
        let period_ns = period_ns.max(100_000);
        let shared = Arc::new(Mutex::new(Some(plant)));
        let stop = Arc::new(AtomicBool::new(false));
        let steps = Arc::new(std::sync::atomic::AtomicU64::new(0));
        let (sh, st, n) = (Arc::clone(&shared), Arc::clone(&stop), Arc::clone(&steps));
        let spawned = std::thread::Builder::new()
            .name("rcs-keepalive".into())
            .spawn(move || {
                let clock = MonotonicClock;
                let mut last = clock.now();
                let mut next = last;
                while !st.load(Ordering::Relaxed) {
                    next = next.plus_nanos(period_ns);
                    clock.sleep_until(next);
                    if st.load(Ordering::Relaxed) {
                        break;
                    }
                    let now = clock.now();
                    let dt = now.saturating_since(last).as_secs_f64();
                    last = now;
                    if let Some(p) = sh.lock().unwrap_or_else(PoisonError::into_inner).as_mut() {
                        step(p, dt);
                    }
                    n.fetch_add(1, Ordering::Relaxed);
                    // Behind by more than a period (the machine stalled): no burst of
                    // catch-up steps, the next one a period from now.
                    if next.plus_nanos(period_ns) < now {
                        next = now;
                    }
                }
            });
        match spawned {
            Ok(t) => Ok(Self {
                own: None,
                keeper: Some(Keeper {
                    shared,
                    stop,
                    thread: Some(t),
                }),
                steps,
            }),
            Err(e) => {
                let p = shared.lock().unwrap_or_else(PoisonError::into_inner).take();
                match p {
                    Some(p) => Err((p, e.to_string())),
                    None => unreachable!("the plant is only taken by the keeper's finish"),
                }
            }
        }
    }
}

impl<P> Kept<P> {
    /// Keep-alive steps run so far.
    #[must_use]
    pub fn keep_alive_steps(&self) -> u64 {
        self.steps.load(Ordering::Relaxed)
    }

    /// `true` while the keeper thread runs (before [`Plant::take_over`]).
    #[must_use]
    pub fn is_kept(&self) -> bool {
        self.keeper.is_some()
    }

    /// The plant (after [`Plant::take_over`]).
    #[must_use]
    pub fn inner(&self) -> Option<&P> {
        self.own.as_ref()
    }

    fn shared(&self) -> Option<MutexGuard<'_, Option<P>>> {
        self.keeper
            .as_ref()
            .map(|k| k.shared.lock().unwrap_or_else(PoisonError::into_inner))
    }

    fn with<R>(&self, dflt: R, f: impl FnOnce(&P) -> R) -> R {
        if let Some(p) = &self.own {
            return f(p);
        }
        match self.shared() {
            Some(g) => g.as_ref().map_or(dflt, f),
            None => dflt,
        }
    }

    fn with_mut<R>(&mut self, dflt: R, f: impl FnOnce(&mut P) -> R) -> R {
        if let Some(p) = &mut self.own {
            return f(p);
        }
        match self.shared() {
            Some(mut g) => g.as_mut().map_or(dflt, f),
            None => dflt,
        }
    }
}

impl<P: Plant> Plant for Kept<P> {
    fn actuator_count(&self) -> usize {
        self.with(0, Plant::actuator_count)
    }
    fn write_valves(&mut self, valve_commands: &[f64]) -> Result<(), PlantFault> {
        self.with_mut(Err(PlantFault::Communication), |p| {
            p.write_valves(valve_commands)
        })
    }
    fn advance(&mut self, dt_s: f64) {
        self.with_mut((), |p| p.advance(dt_s));
    }
    fn read(&mut self, out: &mut [Reading]) -> Result<(), PlantFault> {
        self.with_mut(Err(PlantFault::Communication), |p| p.read(out))
    }
    fn fault(&self) -> Option<PlantFault> {
        self.with(Some(PlantFault::Communication), Plant::fault)
    }
    fn describe(&self) -> String {
        self.with(String::new(), Plant::describe)
    }
    fn counters(&self) -> Option<String> {
        self.with(None, Plant::counters)
    }
    fn io_totals(&self) -> IoTotals {
        self.with(IoTotals::default(), Plant::io_totals)
    }
    fn node_io(&self, out: &mut [NodeIo; MAX_NODES]) -> usize {
        self.with(0, |p| p.node_io(out))
    }
    fn object_positions_m(&self, out: &mut [[f64; 2]]) -> bool {
        self.with(false, |p| p.object_positions_m(out))
    }
    fn physics(&self, out: &mut super::physics::PhysicsSnapshot) -> bool {
        self.with(false, |p| p.physics(out))
    }
    fn take_over(&mut self) {
        if let Some(mut k) = self.keeper.take() {
            self.own = k.finish();
        }
        if let Some(p) = &mut self.own {
            p.take_over();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::{Duration, Instant};

    /// Counts the keep-alive steps it saw and the time they let pass.
    #[derive(Debug, Default)]
    struct Counting {
        steps: u64,
        kept_s: f64,
        loop_advances: u64,
    }

    impl Plant for Counting {
        fn actuator_count(&self) -> usize {
            3
        }
        fn write_valves(&mut self, _: &[f64]) -> Result<(), PlantFault> {
            Ok(())
        }
        fn advance(&mut self, _: f64) {
            self.loop_advances += 1;
        }
        fn read(&mut self, out: &mut [Reading]) -> Result<(), PlantFault> {
            out.fill(Reading {
                pressure_kpa: self.steps as f64,
                length_m: 0.1,
            });
            Ok(())
        }
        fn fault(&self) -> Option<PlantFault> {
            None
        }
        fn describe(&self) -> String {
            "counting".into()
        }
    }

    fn step(p: &mut Counting, dt_s: f64) {
        p.steps += 1;
        p.kept_s += dt_s;
    }

    #[test]
    fn keeper_steps_until_take_over_then_the_plant_is_the_loops() {
        let mut k = Kept::start(Counting::default(), 1_000_000, step).expect("thread");
        assert!(k.is_kept());
        assert_eq!(k.actuator_count(), 3);
        assert_eq!(k.describe(), "counting");
        let t0 = Instant::now();
        while k.keep_alive_steps() < 5 {
            assert!(
                t0.elapsed() < Duration::from_secs(30),
                "keeper never stepped"
            );
            std::thread::sleep(Duration::from_millis(2));
        }
        // Reads during set-up go to the kept plant (under the lock).
        let mut r = [Reading::MISSING; 3];
        k.read(&mut r).expect("read");
        assert!(r[0].pressure_kpa >= 5.0);
        k.take_over();
        assert!(!k.is_kept());
        let after = k.keep_alive_steps();
        let inner = k.inner().expect("owned after take-over");
        assert_eq!(inner.steps, after, "every counted step reached the plant");
        assert!(inner.kept_s > 0.0);
        std::thread::sleep(Duration::from_millis(20));
        assert_eq!(k.keep_alive_steps(), after, "no step after take-over");
        k.advance(0.002);
        assert_eq!(k.inner().expect("owned").loop_advances, 1);
        // A second take-over is harmless.
        k.take_over();
        assert_eq!(k.inner().expect("owned").steps, after);
    }

    #[test]
    fn dropping_a_kept_plant_stops_its_keeper() {
        let k = Kept::start(Counting::default(), 1_000_000, step).expect("thread");
        let steps = Arc::clone(&k.steps);
        drop(k);
        let n = steps.load(Ordering::Relaxed);
        std::thread::sleep(Duration::from_millis(20));
        assert_eq!(steps.load(Ordering::Relaxed), n);
    }
}
