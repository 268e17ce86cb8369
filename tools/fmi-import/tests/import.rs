//! The importer against the project's own TwoLinkArm FMU (`cargo xtask package` writes it;
//! `cargo xtask test` packages first). Without it a plain `cargo test` skips these tests,
//! saying so, except under CI, where a missing FMU fails.

use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use fmi_import::{ErrorKind, Fmu, LogRecord, Options, Status};

fn arm_fmu() -> Option<PathBuf> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../target/fmu/TwoLinkArm.fmu");
    if path.exists() {
        return Some(path);
    }
    let why = format!("{} is missing: run `cargo xtask package` first", path.display());
    assert!(std::env::var_os("CI").is_none(), "{why}");
    eprintln!("skipped: {why}");
    None
}

fn capture() -> (Options, Arc<Mutex<Vec<LogRecord>>>) {
    let logs = Arc::new(Mutex::new(Vec::new()));
    let sink = logs.clone();
    let options = Options {
        sink: Arc::new(move |r: &LogRecord| sink.lock().unwrap().push(r.clone())),
        ..Options::default()
    };
    (options, logs)
}

#[test]
fn steps_saves_and_restores_state_on_another_thread() {
    let Some(arm) = arm_fmu() else { return };
    let fmu = Fmu::open(&arm, &Options::default()).unwrap();
    let md = fmu.description();
    let vr = |name: &str| md.variable(name).unwrap().value_reference;
    let mut arm = fmu.instantiate("arm", false).unwrap();
    arm.setup_experiment(None, 0.0, None).unwrap();
    arm.set_real(&[vr("q0[1]")], &[0.5]).unwrap();
    arm.enter_initialization_mode().unwrap();
    arm.exit_initialization_mode().unwrap();
    let q1 = vr("q[1]");
    let state = arm.get_state().unwrap();
    let bytes = arm.serialize_state(&state).unwrap();
    // The instance is Send: finish the run on another thread.
    let (mut arm, first) = std::thread::spawn(move || {
        let mut q = [0.0];
        for k in 0..100 {
            arm.do_step(k as f64 * 1e-3, 1e-3, false).unwrap();
        }
        arm.get_real(&[q1], &mut q).unwrap();
        (arm, q[0])
    })
    .join()
    .unwrap();
    arm.set_state(&state).unwrap();
    arm.free_state(state).unwrap();
    let restored = arm.deserialize_state(&bytes).unwrap();
    arm.set_state(&restored).unwrap();
    for k in 0..100 {
        arm.do_step(k as f64 * 1e-3, 1e-3, false).unwrap();
    }
    let mut q = [0.0];
    arm.get_real(&[vr("q[1]")], &mut q).unwrap();
    assert_eq!(q[0], first);
    assert!(q[0] < 0.5);
    assert_eq!(arm.get_real_status(2).unwrap(), 0.1);
}

#[test]
fn errors_carry_the_status_and_the_fmus_reason() {
    let (options, logs) = capture();
    let Some(arm) = arm_fmu() else { return };
    let fmu = Fmu::open(&arm, &options).unwrap();
    let mut arm = fmu.instantiate("arm", false).unwrap();
    let err = arm.do_step(0.0, 1e-3, false).unwrap_err();
    assert_eq!(err.kind(), ErrorKind::Call(Status::Error));
    assert!(err.message().contains("arm: fmi2DoStep returned Error"), "{err}");
    assert!(matches!(arm.get_status(0), Err(e) if e.kind() == ErrorKind::Call(Status::Error)));
    let logs = logs.lock().unwrap();
    assert!(
        logs.iter()
            .any(|r| r.instance == "arm" && r.message.contains("not allowed in state instantiated")),
        "{logs:?}"
    );
}

#[test]
fn a_wrong_guid_gives_an_error_and_the_logged_reason() {
    let (options, logs) = capture();
    let Some(arm) = arm_fmu() else { return };
    let fmu = Fmu::open(&arm, &options).unwrap();
    let err = fmu.instantiate_with_guid("arm", "{nope}").err().unwrap();
    assert!(err.message().contains("fmi2Instantiate returned NULL"), "{err}");
    assert!(
        logs.lock()
            .unwrap()
            .iter()
            .any(|r| r.message.contains("GUID mismatch"))
    );
}
