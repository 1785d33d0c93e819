//! The project's one JNI error policy: every error of a native method and every panic becomes
//! a typed Java exception, `dev.gyrofuse.GyroFuseException`'s subclass for the code's area
//! (1xx `InvalidArgumentException`, 2xx `GyroRejectedException`, 3xx
//! `FrameUnavailableException`, 4xx `ModelException`, 5xx `SyncRefusedException`, 9xx
//! `GyroFuseInternalException`), carrying
//! the code and the C
//! message. A Java exception already pending (the JVM ran out of memory, say) is left to
//! propagate unchanged; any other failed JNI call is `GYROFUSE_INTERNAL`; a panic is
//! `GYROFUSE_PANIC`. The exception classes are looked up once, when the library is loaded
//! ([`cache_classes`], from `JNI_OnLoad`).
//!
//! This module decides how errors reach Java; it does not decide what is an error.

use std::any::Any;
use std::fmt;
use std::sync::OnceLock;

use jni::errors::ErrorPolicy;
use jni::objects::{Global, JClass, JThrowable};
use jni::{Env, JValue, jni_sig, jni_str};

use crate::result::gyrofuse_result::{self, *};

/// The error of a native method.
#[derive(Debug)]
pub enum Error {
    /// A gyrofuse result code, with an optional detail appended to its message.
    Gyro(gyrofuse_result, String),
    /// A JNI call failed (a pending Java exception is `jni::errors::Error::JavaException`).
    Jni(jni::errors::Error),
}

impl Error {
    /// `code` with a detail (which argument, which size), for the exception's message.
    pub fn detail(code: gyrofuse_result, detail: impl Into<String>) -> Self {
        Self::Gyro(code, detail.into())
    }

    /// The code and message the Java exception carries; `None`: a Java exception is pending.
    fn code_and_message(&self) -> Option<(gyrofuse_result, String)> {
        let message = |code: gyrofuse_result| code.message().to_string_lossy().into_owned();
        match self {
            Self::Gyro(code, detail) if detail.is_empty() => Some((*code, message(*code))),
            Self::Gyro(code, detail) => Some((*code, format!("{}: {detail}", message(*code)))),
            Self::Jni(jni::errors::Error::JavaException) => None,
            Self::Jni(e) => Some((
                GYROFUSE_INTERNAL,
                format!("{}: JNI call failed: {e}", message(GYROFUSE_INTERNAL)),
            )),
        }
    }
}

impl From<crate::network::ModelError> for Error {
    fn from(e: crate::network::ModelError) -> Self {
        Self::Gyro(e.code, e.message)
    }
}

impl From<gyrofuse_result> for Error {
    fn from(code: gyrofuse_result) -> Self {
        Self::Gyro(code, String::new())
    }
}

impl From<jni::errors::Error> for Error {
    fn from(e: jni::errors::Error) -> Self {
        Self::Jni(e)
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.code_and_message() {
            Some((code, message)) => write!(f, "{message} (gyrofuse code {})", code as i32),
            None => f.write_str("a Java exception is pending"),
        }
    }
}

impl std::error::Error for Error {}

/// `Ok(())` for `GYROFUSE_OK`, the code as an error otherwise.
pub fn check(code: gyrofuse_result) -> Result<(), Error> {
    if code.is_ok() { Ok(()) } else { Err(code.into()) }
}

/// The Java exception class of a code, by area. Keep in sync with the subclasses of
/// `dev.gyrofuse.GyroFuseException` (android-shim/java/src/main/java/dev/gyrofuse/).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Area {
    /// 1xx: `InvalidArgumentException`.
    InvalidArgument,
    /// 2xx: `GyroRejectedException`.
    GyroRejected,
    /// 3xx: `FrameUnavailableException`.
    FrameUnavailable,
    /// 4xx: `ModelException`.
    Model,
    /// 5xx: `SyncRefusedException`.
    Sync,
    /// 9xx and anything else (`GYROFUSE_OK` as an error would be a bug):
    /// `GyroFuseInternalException`.
    Internal,
}

impl Area {
    /// The area of `code`.
    pub fn of(code: gyrofuse_result) -> Self {
        match code as i32 / 100 {
            1 => Self::InvalidArgument,
            2 => Self::GyroRejected,
            3 => Self::FrameUnavailable,
            4 => Self::Model,
            5 => Self::Sync,
            _ => Self::Internal,
        }
    }
}

/// The six exception classes, as global references made once.
struct Classes([Global<JClass<'static>>; 6]);

static CLASSES: OnceLock<Classes> = OnceLock::new();

/// Looks up and keeps the exception classes. Called from `JNI_OnLoad`, on the thread that
/// loads the library, whose class loader finds `dev.gyrofuse` (a native thread of an Android
/// app would not); again lazily if it has not run.
pub fn cache_classes(env: &mut Env<'_>) -> jni::errors::Result<()> {
    if CLASSES.get().is_some() {
        return Ok(());
    }
    let mut global = |name| -> jni::errors::Result<Global<JClass<'static>>> {
        let local = env.find_class(name)?;
        env.new_global_ref(&local)
    };
    let classes = Classes([
        global(jni_str!("dev/gyrofuse/InvalidArgumentException"))?,
        global(jni_str!("dev/gyrofuse/GyroRejectedException"))?,
        global(jni_str!("dev/gyrofuse/FrameUnavailableException"))?,
        global(jni_str!("dev/gyrofuse/GyroFuseInternalException"))?,
        global(jni_str!("dev/gyrofuse/ModelException"))?,
        global(jni_str!("dev/gyrofuse/SyncRefusedException"))?,
    ]);
    // Another thread may have won the race; its classes are the same.
    let _ = CLASSES.set(classes);
    Ok(())
}

/// Throws the exception of `code` with `message`; returns the JNI error if that failed.
fn throw(env: &mut Env<'_>, code: gyrofuse_result, message: &str) -> jni::errors::Result<()> {
    cache_classes(env)?;
    let Some(Classes(classes)) = CLASSES.get() else {
        return Err(jni::errors::Error::UninitializedJavaVM);
    };
    let class = match Area::of(code) {
        Area::InvalidArgument => &classes[0],
        Area::GyroRejected => &classes[1],
        Area::FrameUnavailable => &classes[2],
        Area::Internal => &classes[3],
        Area::Model => &classes[4],
        Area::Sync => &classes[5],
    };
    let message = env.new_string(message)?;
    // The package-private (int code, String message) constructor of each subclass.
    let exception = env.new_object(
        class,
        jni_sig!("(ILjava/lang/String;)V"),
        &[JValue::Int(code as i32), JValue::Object(&message)],
    )?;
    let exception = env.cast_local::<JThrowable>(exception)?;
    match env.throw(exception) {
        // `throw` reports the now pending exception as an error: that is the success here.
        Err(jni::errors::Error::JavaException) | Ok(()) => Ok(()),
        Err(e) => Err(e),
    }
}

/// Throws the typed exception of `code`, or at least some exception: if building ours failed
/// without leaving one pending, a `java.lang.Error` with the same message.
fn throw_or_fallback(env: &mut Env<'_>, code: gyrofuse_result, message: &str) {
    if throw(env, code, message).is_err() && !env.exception_check() {
        let fallback =
            format!("{message} (gyrofuse code {}; its exception could not be made)", code as i32);
        let fallback = jni::strings::JNIString::from(fallback);
        let _ = env.throw_new(jni_str!("java/lang/Error"), fallback);
    }
}

/// The text of a panic payload.
fn panic_text(payload: &(dyn Any + Send)) -> &str {
    payload
        .downcast_ref::<&'static str>()
        .copied()
        .or_else(|| payload.downcast_ref::<String>().map(String::as_str))
        .unwrap_or("a panic without a message")
}

/// The policy of every native method: `with_env(..).resolve::<ProjectPolicy>()`.
#[derive(Debug)]
pub struct ProjectPolicy;

impl<T: Default> ErrorPolicy<T, Error> for ProjectPolicy {
    type Captures<'unowned_env_local: 'native_method, 'native_method> = ();

    fn on_error<'unowned_env_local: 'native_method, 'native_method>(
        env: &mut Env<'unowned_env_local>,
        _: &mut (),
        err: Error,
    ) -> jni::errors::Result<T> {
        match err.code_and_message() {
            // A Java exception (from a JNI call) is already on its way: let it go on.
            None => {}
            Some(_) if env.exception_check() => {}
            Some((code, message)) => throw_or_fallback(env, code, &message),
        }
        Ok(T::default())
    }

    fn on_panic<'unowned_env_local: 'native_method, 'native_method>(
        env: &mut Env<'unowned_env_local>,
        _: &mut (),
        payload: Box<dyn Any + Send + 'static>,
    ) -> jni::errors::Result<T> {
        // A panic may have left an exception pending (a JNI call before it): ours replaces it,
        // since the panic is the bug to report.
        if env.exception_check() {
            env.exception_clear();
        }
        let message = format!(
            "{}: {}",
            GYROFUSE_PANIC.message().to_string_lossy(),
            panic_text(payload.as_ref())
        );
        throw_or_fallback(env, GYROFUSE_PANIC, &message);
        // Dropping a payload can itself panic; keep it out of the JVM's frames.
        if let Err(again) = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| drop(payload)))
        {
            std::mem::forget(again);
        }
        Ok(T::default())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_code_has_its_area() {
        for code in gyrofuse_result::ALL {
            let want = match code as i32 {
                100..=199 => Area::InvalidArgument,
                200..=299 => Area::GyroRejected,
                300..=399 => Area::FrameUnavailable,
                400..=499 => Area::Model,
                500..=599 => Area::Sync,
                _ => Area::Internal,
            };
            assert_eq!(Area::of(code), want, "{code:?}");
        }
        assert_eq!(Area::of(GYROFUSE_PANIC), Area::Internal);
    }

    #[test]
    fn messages_carry_the_c_message_and_detail() {
        let e = Error::detail(GYROFUSE_BUFFER_TOO_SMALL, "out holds 3 floats");
        assert_eq!(
            e.to_string(),
            "the output buffer is too small: out holds 3 floats (gyrofuse code 102)"
        );
        assert_eq!(Error::from(GYROFUSE_GAP).code_and_message().unwrap().0, GYROFUSE_GAP);
        assert!(Error::Jni(jni::errors::Error::JavaException).code_and_message().is_none());
        let (code, m) = Error::Jni(jni::errors::Error::WrongObjectType).code_and_message().unwrap();
        assert_eq!(code, GYROFUSE_INTERNAL);
        assert!(m.contains("JNI call failed"), "{m}");
        assert_eq!(check(GYROFUSE_OK).ok(), Some(()));
    }

    #[test]
    fn panic_payload_text() {
        assert_eq!(panic_text(&"static"), "static");
        assert_eq!(panic_text(&String::from("owned")), "owned");
        assert_eq!(panic_text(&42), "a panic without a message");
    }
}
