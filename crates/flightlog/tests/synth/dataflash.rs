//! A DataFlash writer for tests: `FMT` records and data records laid out byte by byte as
//! ArduPilot's `AP_Logger` writes them (little-endian, packed, `A3 95 type` before each).

pub const HEAD: [u8; 2] = [0xA3, 0x95];
pub const FMT: u8 = 0x80;
pub const FMT_LEN: usize = 89;

// The type ids ArduCopter 4.1 gives these messages (any unused id would do).
pub const PARM: u8 = 64;
pub const MSG: u8 = 91;
pub const RCOU: u8 = 94;
pub const ATT: u8 = 100;
pub const RATE: u8 = 103;
pub const ERR: u8 = 201;

/// Bytes per format character, as `AP_Logger/LogStructure.h` lists them.
pub fn char_size(c: char) -> usize {
    match c {
        'b' | 'B' | 'M' => 1,
        'h' | 'H' | 'c' | 'C' | 'g' => 2,
        'i' | 'I' | 'e' | 'E' | 'f' | 'L' | 'n' => 4,
        'q' | 'Q' | 'd' => 8,
        'N' => 16,
        'Z' | 'a' => 64,
        other => panic!("no size for {other:?}"),
    }
}

fn padded(text: &str, len: usize) -> Vec<u8> {
    let mut bytes = text.as_bytes().to_vec();
    assert!(bytes.len() <= len, "{text:?} longer than {len}");
    bytes.resize(len, 0);
    bytes
}

/// One `FMT` record with an explicit length (for damaged definitions).
pub fn fmt_record(type_id: u8, length: u8, name: &str, format: &str, labels: &str) -> Vec<u8> {
    let mut out = vec![HEAD[0], HEAD[1], FMT, type_id, length];
    out.extend(padded(name, 4));
    out.extend(padded(format, 16));
    out.extend(padded(labels, 64));
    assert_eq!(out.len(), FMT_LEN);
    out
}

/// The little-endian payload of one record, field by field.
#[derive(Default, Clone)]
pub struct Payload(pub Vec<u8>);

impl Payload {
    pub fn u8(mut self, v: u8) -> Self {
        self.0.push(v);
        self
    }
    pub fn i16(mut self, v: i16) -> Self {
        self.0.extend_from_slice(&v.to_le_bytes());
        self
    }
    pub fn u16(mut self, v: u16) -> Self {
        self.0.extend_from_slice(&v.to_le_bytes());
        self
    }
    pub fn f32(mut self, v: f32) -> Self {
        self.0.extend_from_slice(&v.to_le_bytes());
        self
    }
    pub fn u64(mut self, v: u64) -> Self {
        self.0.extend_from_slice(&v.to_le_bytes());
        self
    }
    pub fn text(mut self, v: &str, len: usize) -> Self {
        self.0.extend(padded(v, len));
        self
    }
}

#[derive(Clone)]
pub struct DataFlashBuilder {
    pub bytes: Vec<u8>,
}

impl Default for DataFlashBuilder {
    /// Starts, as ArduPilot does, with `FMT`'s own definition.
    fn default() -> Self {
        Self {
            bytes: fmt_record(
                FMT,
                FMT_LEN as u8,
                "FMT",
                "BBnNZ",
                "Type,Length,Name,Format,Columns",
            ),
        }
    }
}

impl DataFlashBuilder {
    /// Defines a type, its length computed from the format.
    pub fn define(&mut self, type_id: u8, name: &str, format: &str, labels: &str) -> &mut Self {
        let length = 3 + format.chars().map(char_size).sum::<usize>();
        let record = fmt_record(type_id, u8::try_from(length).unwrap(), name, format, labels);
        self.bytes.extend(record);
        self
    }

    /// ArduCopter 4.1's definitions of the messages the reader uses.
    pub fn copter_formats(&mut self) -> &mut Self {
        self.define(PARM, "PARM", "QNf", "TimeUS,Name,Value")
            .define(MSG, "MSG", "QZ", "TimeUS,Message")
            .define(
                RCOU,
                "RCOU",
                "QHHHHHHHHHHHHHH",
                "TimeUS,C1,C2,C3,C4,C5,C6,C7,C8,C9,C10,C11,C12,C13,C14",
            )
            .define(
                ATT,
                "ATT",
                "QccccCCCCB",
                "TimeUS,DesRoll,Roll,DesPitch,Pitch,DesYaw,Yaw,ErrRP,ErrYaw,AEKF",
            )
            .define(
                RATE,
                "RATE",
                "Qffffffffffff",
                "TimeUS,RDes,R,ROut,PDes,P,POut,YDes,Y,YOut,ADes,A,AOut",
            )
            .define(ERR, "ERR", "QBB", "TimeUS,Subsys,ECode")
    }

    pub fn record(&mut self, type_id: u8, payload: &Payload) -> &mut Self {
        self.bytes.extend_from_slice(&[HEAD[0], HEAD[1], type_id]);
        self.bytes.extend_from_slice(&payload.0);
        self
    }

    /// `ATT` with angles in centidegrees, as ArduCopter stores them.
    pub fn att(&mut self, time_us: u64, des: [i32; 3], measured: [i32; 3]) -> &mut Self {
        let p = Payload::default()
            .u64(time_us)
            .i16(des[0] as i16)
            .i16(measured[0] as i16)
            .i16(des[1] as i16)
            .i16(measured[1] as i16)
            .u16(des[2] as u16)
            .u16(measured[2] as u16)
            .u16(0)
            .u16(0)
            .u8(3);
        self.record(ATT, &p)
    }

    /// `RATE` with desired and measured body rates in deg/s.
    pub fn rate(&mut self, time_us: u64, des: [f32; 3], measured: [f32; 3]) -> &mut Self {
        let mut p = Payload::default().u64(time_us);
        for axis in 0..3 {
            p = p.f32(des[axis]).f32(measured[axis]).f32(0.1);
        }
        p = p.f32(0.0).f32(0.0).f32(0.5);
        self.record(RATE, &p)
    }

    pub fn rcou(&mut self, time_us: u64, pwm: [u16; 14]) -> &mut Self {
        let p = pwm
            .iter()
            .fold(Payload::default().u64(time_us), |p, &v| p.u16(v));
        self.record(RCOU, &p)
    }

    pub fn parm(&mut self, time_us: u64, name: &str, value: f32) -> &mut Self {
        let p = Payload::default().u64(time_us).text(name, 16).f32(value);
        self.record(PARM, &p)
    }

    pub fn msg(&mut self, time_us: u64, text: &str) -> &mut Self {
        let p = Payload::default().u64(time_us).text(text, 64);
        self.record(MSG, &p)
    }

    pub fn err(&mut self, time_us: u64, subsystem: u8, code: u8) -> &mut Self {
        let p = Payload::default().u64(time_us).u8(subsystem).u8(code);
        self.record(ERR, &p)
    }
}

/// Where `ATT` `i` of [`hover`] lies: roll and pitch a few degrees, yaw sweeping through north
/// (359° → 0°) so that the wrap is exercised.
pub fn hover_angles(i: u64) -> ([i32; 3], [i32; 3]) {
    let k = i as i32;
    let des = [10 * (k % 7) - 30, -5 * (k % 5), (35_800 + 10 * k) % 36_000];
    let measured = [des[0] + 12, des[1] - 8, (des[2] + 35_990) % 36_000];
    (des, measured)
}

/// A synthetic ArduCopter hover: parameters, then `n` passes at `hz` each writing `ATT`, `RATE`
/// (13 µs later, as on real hardware) and `RCOU`.
pub fn hover(n: u64, hz: u64, log_bitmask: f32) -> Vec<u8> {
    let mut b = DataFlashBuilder::default();
    b.copter_formats();
    let t0 = 50_000_000;
    b.msg(t0, "ArduCopter V4.1.3 (2fb939a1)");
    for (name, value) in [
        ("FRAME_CLASS", 1.0),
        ("FRAME_TYPE", 1.0),
        ("LOG_BITMASK", log_bitmask),
        ("SCHED_LOOP_RATE", 400.0),
        ("SERVO1_FUNCTION", 33.0),
        ("SERVO2_FUNCTION", 34.0),
        ("ATC_RAT_RLL_P", 0.135),
    ] {
        b.parm(t0 + 10, name, value);
    }
    let period = 1_000_000 / hz;
    for i in 0..n {
        let t = t0 + 1000 + i * period;
        let (des, measured) = hover_angles(i);
        b.att(t, des, measured);
        b.rate(t + 13, [1.0, 2.0, 3.0], [0.5 * i as f32, -1.5, 90.0]);
        let mut pwm = [0_u16; 14];
        pwm[..4].copy_from_slice(&[1500 + i as u16, 1510, 1520, 1530]);
        b.rcou(t + 40, pwm);
    }
    b.bytes
}
