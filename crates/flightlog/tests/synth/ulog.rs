//! A ULog writer for tests: header, flag bits, formats, subscriptions, data, strings.

/// Offset of the first appended-data offset inside the file: header (16), message header
/// (3), compat (8) and incompat (8) flag bytes.
const APPENDED_OFFSETS_AT: usize = 16 + 3 + 16;
const INCOMPAT_AT: usize = 16 + 3 + 8;

pub const ATTITUDE_FORMAT: &str = "vehicle_attitude:uint64_t timestamp;uint64_t timestamp_sample;\
float[4] q;float[4] delta_q_reset;uint8_t quat_reset_counter;uint8_t[7] _padding0;";
pub const ANGULAR_VELOCITY_FORMAT: &str = "vehicle_angular_velocity:uint64_t timestamp;\
uint64_t timestamp_sample;float[3] xyz;float[3] xyz_derivative;";
pub const SETPOINT_FORMAT: &str = "vehicle_attitude_setpoint:uint64_t timestamp;\
float yaw_sp_move_rate;float[4] q_d;float[3] thrust_body;bool reset_integral;\
bool fw_control_yaw_wheel;uint8_t[2] _padding0;";
/// The PX4 1.7-era layout: rates inside vehicle_attitude, Euler and `q_d_valid` in the setpoint.
pub const OLD_ATTITUDE_FORMAT: &str = "vehicle_attitude:uint64_t timestamp;float rollspeed;\
float pitchspeed;float yawspeed;float[4] q;uint8_t[4] _padding0;";
pub const OLD_SETPOINT_FORMAT: &str = "vehicle_attitude_setpoint:uint64_t timestamp;\
float roll_body;float pitch_body;float yaw_body;float yaw_sp_move_rate;float[4] q_d;\
float thrust;bool q_d_valid;uint8_t[3] _padding0;";
pub const RFLY_FORMAT: &str = "rfly_ctrl_lxl:uint64_t timestamp;uint32_t index;uint32_t id;\
uint32_t mode;float[16] controls;uint8_t[4] _padding0;";

#[derive(Default)]
pub struct Payload(pub Vec<u8>);

impl Payload {
    pub fn u64(mut self, v: u64) -> Self {
        self.0.extend_from_slice(&v.to_le_bytes());
        self
    }
    pub fn u32(mut self, v: u32) -> Self {
        self.0.extend_from_slice(&v.to_le_bytes());
        self
    }
    pub fn u8(mut self, v: u8) -> Self {
        self.0.push(v);
        self
    }
    pub fn f32s(mut self, v: &[f32]) -> Self {
        for x in v {
            self.0.extend_from_slice(&x.to_le_bytes());
        }
        self
    }
}

pub struct UlogBuilder {
    pub bytes: Vec<u8>,
}

impl UlogBuilder {
    /// Header and a flag-bits message without appended data.
    pub fn new(start_us: u64) -> Self {
        let mut bytes = b"ULog\x01\x12\x35\x01".to_vec();
        bytes.extend_from_slice(&start_us.to_le_bytes());
        let mut b = Self { bytes };
        b.message(b'B', &[0; 40]);
        b
    }

    /// Header only, as ULog files before the flag-bits message existed.
    pub fn without_flag_bits(start_us: u64) -> Self {
        let mut bytes = b"ULog\x01\x12\x35\x01".to_vec();
        bytes.extend_from_slice(&start_us.to_le_bytes());
        Self { bytes }
    }

    pub fn message(&mut self, kind: u8, body: &[u8]) -> &mut Self {
        self.bytes
            .extend_from_slice(&u16::try_from(body.len()).unwrap().to_le_bytes());
        self.bytes.push(kind);
        self.bytes.extend_from_slice(body);
        self
    }

    pub fn format(&mut self, text: &str) -> &mut Self {
        self.message(b'F', text.as_bytes())
    }

    pub fn subscribe(&mut self, multi_id: u8, msg_id: u16, name: &str) -> &mut Self {
        let mut body = vec![multi_id];
        body.extend_from_slice(&msg_id.to_le_bytes());
        body.extend_from_slice(name.as_bytes());
        self.message(b'A', &body)
    }

    pub fn data(&mut self, msg_id: u16, payload: Payload) -> &mut Self {
        let mut body = msg_id.to_le_bytes().to_vec();
        body.extend_from_slice(&payload.0);
        self.message(b'D', &body)
    }

    pub fn tagged_string(&mut self, tag: u16, timestamp: u64, text: &str) -> &mut Self {
        let mut body = vec![b'6'];
        body.extend_from_slice(&tag.to_le_bytes());
        body.extend_from_slice(&timestamp.to_le_bytes());
        body.extend_from_slice(text.as_bytes());
        self.message(b'C', &body)
    }

    pub fn string(&mut self, timestamp: u64, text: &str) -> &mut Self {
        let mut body = vec![b'6'];
        body.extend_from_slice(&timestamp.to_le_bytes());
        body.extend_from_slice(text.as_bytes());
        self.message(b'L', &body)
    }

    pub fn sync(&mut self) -> &mut Self {
        self.message(b'S', &[0x2F, 0x73, 0x13, 0x20, 0x25, 0x0C, 0xBB, 0x12])
    }

    /// Marks data as appended at these offsets (sets the incompat flag and the offset list).
    pub fn set_appended_offsets(&mut self, offsets: &[u64]) -> &mut Self {
        self.bytes[INCOMPAT_AT] = 1;
        for (i, off) in offsets.iter().enumerate() {
            let at = APPENDED_OFFSETS_AT + 8 * i;
            self.bytes[at..at + 8].copy_from_slice(&off.to_le_bytes());
        }
        self
    }

    pub fn len(&self) -> usize {
        self.bytes.len()
    }
}

pub fn attitude_payload(t: u64, q: [f32; 4]) -> Payload {
    // Trailing padding is not logged, as PX4 does.
    Payload::default()
        .u64(t)
        .u64(t)
        .f32s(&q)
        .f32s(&[0.0; 4])
        .u8(0)
}

pub fn angular_velocity_payload(t: u64, xyz: [f32; 3]) -> Payload {
    Payload::default().u64(t).u64(t).f32s(&xyz).f32s(&[0.0; 3])
}

pub fn setpoint_payload(t: u64, q_d: [f32; 4]) -> Payload {
    Payload::default()
        .u64(t)
        .f32s(&[0.0])
        .f32s(&q_d)
        .f32s(&[0.0, 0.0, -0.5])
        .u8(0)
        .u8(0)
}

pub fn rfly_payload(t: u64, mode: u32, index: u32, controls: [f32; 4]) -> Payload {
    let mut all = [0.0_f32; 16];
    all[..4].copy_from_slice(&controls);
    Payload::default()
        .u64(t)
        .u32(index)
        .u32(0)
        .u32(mode)
        .f32s(&all)
}

/// The quaternion of a yaw rotation, (w, x, y, z).
pub fn yaw_q(yaw: f32) -> [f32; 4] {
    [(yaw / 2.0).cos(), 0.0, 0.0, (yaw / 2.0).sin()]
}

/// A small modern log: attitude at 50 Hz, angular velocity at 100 Hz, setpoint at 25 Hz,
/// a second attitude instance that must be ignored, one tagged string, `n` attitude samples.
pub fn modern_log(n: u64) -> Vec<u8> {
    let mut b = UlogBuilder::new(1_000_000);
    b.format(ATTITUDE_FORMAT)
        .format(ANGULAR_VELOCITY_FORMAT)
        .format(SETPOINT_FORMAT)
        .subscribe(0, 0, "vehicle_attitude")
        .subscribe(1, 1, "vehicle_attitude")
        .subscribe(0, 2, "vehicle_angular_velocity")
        .subscribe(0, 3, "vehicle_attitude_setpoint");
    for i in 0..n {
        let t = 2_000_000 + i * 20_000;
        b.data(0, attitude_payload(t, yaw_q(0.01 * i as f32)));
        b.data(1, attitude_payload(t + 7, yaw_q(-1.0)));
        b.data(2, angular_velocity_payload(t, [0.1, 0.2, i as f32]));
        b.data(
            2,
            angular_velocity_payload(t + 10_000, [0.1, 0.2, i as f32 + 0.5]),
        );
        if i % 2 == 0 {
            b.data(3, setpoint_payload(t + 5, yaw_q(0.02 * i as f32)));
        }
        if i == n / 2 {
            b.tagged_string(1, t, "halfway");
        }
    }
    b.bytes
}
