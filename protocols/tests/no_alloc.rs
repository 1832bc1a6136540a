//! The hot paths allocate nothing: answer assembly (steady state), `SMO` encoding, slcan line
//! split/decode/encode, catalogue decode/encode, candump format/parse — and, for the mock,
//! command splitting and parsing and answer encoding into a reused buffer.

use pum_protocols::can::{self, CanFrame, EncoderSample, EncoderStatus, Message, SyncCounter};
use pum_protocols::candump::{self, Timestamp};
use pum_protocols::gcs::{
    AnswerAssembler, Axis, Command, CommandSplitter, SMO_LINE_CAPACITY, answer, encode_smo, reply,
};
use pum_protocols::slcan::{self, LineSplitter, MAX_FRAME_LINE};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|a| a.set(a.get() + 1));
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.with(|a| a.set(a.get() + 1));
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations_in(f: impl FnOnce()) -> u64 {
    let before = ALLOCATIONS.with(Cell::get);
    f();
    ALLOCATIONS.with(Cell::get) - before
}

#[test]
fn hot_paths_do_not_allocate() {
    // The counter counts: a vector allocates.
    assert_eq!(allocations_in(|| drop(std::hint::black_box(vec![1u8]))), 1);

    // Set-up allocations are fine: the assembler's buffer, the mock's reply buffer.
    let mut asm = AnswerAssembler::new();
    let mut replies = Vec::with_capacity(256);
    let mut splitter = CommandSplitter::new();
    let mut lines = LineSplitter::new();
    let answers: &[u8] = b"1=2.5000000\n0\n0x9000\n\xb1\n1 \n2\n1 0x9=32767\n";
    let tpdo = CanFrame::standard(0x181, &[0xc8, 0, 0, 0, 0, 7, 0, 0]).unwrap();
    let sample = Message::EncoderSample(EncoderSample {
        counts: 200,
        status: EncoderStatus::empty(),
        sync_counter: SyncCounter::new(7),
    });

    let n = allocations_in(|| {
        for round in 0..100 {
            // Driver: the drive write and answer assembly + parsing.
            let mut buf = [0u8; SMO_LINE_CAPACITY];
            assert_eq!(encode_smo(Axis::ONE, -32766, &mut buf).len(), 13);
            for piece in answers.chunks(1 + round % 7) {
                let mut input = piece;
                while let Some(a) = asm.feed(&mut input) {
                    let a = a.unwrap();
                    let _ = answer::axis_value::<f64>(a, Axis::ONE);
                    let _ = answer::error_code(a);
                    let _ = answer::status(a);
                    let _ = answer::ready(a);
                    let _ = answer::param_value::<i64>(a, Axis::ONE, 9);
                }
            }
            // Mock box: split and parse the drive write, answer a query into a reused buffer.
            let mut input: &[u8] = b"SMO 1 -32766\n\x07POS? 1\n";
            while let Some(r) = splitter.feed(&mut input) {
                if let Ok(pum_protocols::gcs::Received::Line(line)) = r {
                    let _ = Command::parse(line).unwrap();
                }
            }
            replies.clear();
            reply::axis_values(&mut replies, &[(Axis::ONE, 2.5)]).unwrap();
            reply::error_code(&mut replies, 0).unwrap();
            reply::status(&mut replies, pum_protocols::gcs::Status::SERVO_ON).unwrap();
            // CAN: catalogue both ways, slcan both ways, candump both ways.
            let m = can::from_frame(&tpdo).unwrap();
            let f: CanFrame = can::to_frame(&sample).unwrap();
            assert_eq!(m, sample);
            let mut line = [0u8; MAX_FRAME_LINE];
            let encoded = slcan::encode_frame(&f, Some(0x1234), &mut line).unwrap();
            let mut input = encoded;
            while let Some(l) = lines.feed(&mut input) {
                let (back, _) = slcan::decode_frame::<CanFrame>(l.unwrap().text).unwrap();
                assert_eq!(back, f);
            }
            let mut dump = [0u8; candump::MAX_LINE];
            let text = candump::format(Timestamp::from_micros(123), "can0", &f, &mut dump).unwrap();
            assert_eq!(candump::parse(text.as_bytes()).unwrap().frame, f);
        }
    });
    assert_eq!(n, 0, "allocations in the hot paths");
}
