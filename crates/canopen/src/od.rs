//! The object dictionary entries the octarm bus uses (CiA 301 communication profile and
//! CiA 401 generic I/O profile). Every index here is described in `docs/can-protocol.md`.

/// 1000h device type: low 16 bits = device profile (401), high 16 bits = additional
/// information (bit 0x0004 of it: analog outputs present, 0x0002: analog inputs).
pub const DEVICE_TYPE: u16 = 0x1000;
/// 1001h error register (u8): bit 0 generic, 1 current, 2 voltage, 3 temperature,
/// 4 communication, 5 device profile specific, 7 manufacturer specific.
pub const ERROR_REGISTER: u16 = 0x1001;
/// 1005h COB-ID SYNC.
pub const SYNC_COB_ID: u16 = 0x1005;
/// 1006h communication cycle period (µs).
pub const CYCLE_PERIOD: u16 = 0x1006;
/// 1016h consumer heartbeat time: sub n = node id << 16 | time (ms).
pub const CONSUMER_HEARTBEAT: u16 = 0x1016;
/// 1017h producer heartbeat time (ms, u16).
pub const PRODUCER_HEARTBEAT: u16 = 0x1017;
/// 1018h identity: sub 1 vendor id, 2 product code, 3 revision, 4 serial number.
pub const IDENTITY: u16 = 0x1018;
/// 1029h error behaviour: sub 1 = on communication error (0 pre-operational, 1 no
/// change, 2 stopped).
pub const ERROR_BEHAVIOUR: u16 = 0x1029;
/// 1400h + n: RPDO n+1 communication parameter.
pub const RPDO_COMM: u16 = 0x1400;
/// 1600h + n: RPDO n+1 mapping.
pub const RPDO_MAP: u16 = 0x1600;
/// 1800h + n: TPDO n+1 communication parameter.
pub const TPDO_COMM: u16 = 0x1800;
/// 1A00h + n: TPDO n+1 mapping.
pub const TPDO_MAP: u16 = 0x1A00;
/// 6401h read analog input 16-bit (INTEGER16), sub 1..n.
pub const ANALOG_INPUT_16: u16 = 0x6401;
/// 6411h write analog output 16-bit (INTEGER16), sub 1..n.
pub const ANALOG_OUTPUT_16: u16 = 0x6411;
/// 6443h analog output error mode (u8 per channel): 0 keep the last value on a
/// communication error, 1 take the error value of 6444h.
pub const ANALOG_OUTPUT_ERROR_MODE: u16 = 0x6443;
/// 6444h analog output error value (INTEGER32 per channel): the substitute output.
pub const ANALOG_OUTPUT_ERROR_VALUE: u16 = 0x6444;

/// CiA 401 device profile number (low 16 bits of 1000h).
pub const PROFILE_401: u32 = 401;
