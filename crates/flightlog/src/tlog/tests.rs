use super::*;

fn point(seq: u64, record_us: u64, boot_us: u64) -> ClockPoint {
    ClockPoint {
        seq,
        record_us,
        boot_us,
    }
}

#[test]
fn untimed_messages_are_interpolated_between_their_file_neighbours() {
    let clock = BootClock {
        points: vec![
            point(0, 1_000, 50_000),
            point(2, 1_100, 50_400),
            point(4, 1_100, 51_000),
        ],
    };
    // A quarter of the way from the first to the second point in record time.
    assert_eq!(clock.boot_us(1, 1_025), Some(50_100));
    // A burst (equal record times): halfway in boot time.
    assert_eq!(clock.boot_us(3, 1_100), Some(50_700));
    // Outside the bracket's record times the position is clamped to the bracket.
    assert_eq!(clock.boot_us(1, 5_000), Some(50_400));
    // Before the first and after the last point: that point's offset.
    assert_eq!(clock.boot_us(0, 990), Some(49_990));
    assert_eq!(clock.boot_us(9, 1_300), Some(51_200));
    assert_eq!(BootClock { points: Vec::new() }.boot_us(1, 1), None);
    // An offset that would put the message before boot gives None, not a wrapped time.
    let early = BootClock {
        points: vec![point(1, 1_000_000, 10)],
    };
    assert_eq!(early.boot_us(0, 10), None);
}
