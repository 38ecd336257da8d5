//! The node's object dictionary as served by SDO (expedited upload and download), the
//! objects of `config/octarm-valve-node.eds`: 1000h, 1001h, 1005h, 1016h, 1017h, 1018h,
//! 1029h, the PDO communication and mapping objects 1400h/1401h, 1600h/1601h,
//! 1800h–1802h, 1A00h–1A02h, and the CiA 401 objects 6401h, 6411h, 6443h, 6444h.
//!
//! Rules: a sub-index beyond an object's entries aborts with 0609 0011h, an unknown object
//! with 0602 0000h, a write to a read-only object with 0601 0002h, a write of the wrong
//! length with 0607 0010h and a value out of range with 0609 0030h.

use canopen::od;
use canopen::sdo::{SdoRequest, SdoResponse, abort};

use crate::config::{DEVICE_TYPE, PdoMap};
use crate::io::{AnalogIo, INPUTS, OUTPUTS};
use crate::node::ValveNode;

impl<IO: AnalogIo> ValveNode<IO> {
    /// The SDO server: the answer to one expedited request.
    pub fn sdo(&mut self, req: SdoRequest) -> SdoResponse {
        let (index, sub) = req.address();
        let abort_with = |code| SdoResponse::Abort { index, sub, code };
        match req {
            SdoRequest::Upload { .. } => match self.read_object(index, sub) {
                Ok((v, len)) => SdoResponse::upload_u32(index, sub, v, len),
                Err(code) => abort_with(code),
            },
            SdoRequest::Download { data, len, .. } => {
                let mut b = [0u8; 4];
                let n = usize::from(len).min(4);
                b[..n].copy_from_slice(&data[..n]);
                match self.write_object(index, sub, u32::from_le_bytes(b), len) {
                    Ok(()) => SdoResponse::DownloadOk { index, sub },
                    Err(code) => abort_with(code),
                }
            }
        }
    }

    /// (value, byte length) of an object, or an abort code.
    fn read_object(&self, index: u16, sub: u8) -> Result<(u32, u8), u32> {
        let id = u32::from(self.id.raw());
        let array = |n: u8, f: &dyn Fn(usize) -> (u32, u8)| -> Result<(u32, u8), u32> {
            match sub {
                0 => Ok((u32::from(n), 1)),
                s if s <= n => Ok(f(usize::from(s - 1))),
                _ => Err(abort::NO_SUB),
            }
        };
        let only0 = |v: (u32, u8)| if sub == 0 { Ok(v) } else { Err(abort::NO_SUB) };
        let map_obj = |m: &PdoMap| -> Result<(u32, u8), u32> {
            let e = m.entries();
            match sub {
                0 => Ok((e.len() as u32, 1)),
                s if usize::from(s) <= e.len() => Ok((e[usize::from(s - 1)].to_u32(), 4)),
                s if s <= 8 => Ok((0, 4)),
                _ => Err(abort::NO_SUB),
            }
        };
        let comm = |cob: u32| -> Result<(u32, u8), u32> {
            match sub {
                0 => Ok((2, 1)),
                1 => Ok((cob, 4)),
                2 => Ok((1, 1)),
                _ => Err(abort::NO_SUB),
            }
        };
        let identity = self.cfg.identity;
        match index {
            od::DEVICE_TYPE => only0((DEVICE_TYPE, 4)),
            od::ERROR_REGISTER => only0((u32::from(self.error_register), 1)),
            od::SYNC_COB_ID => only0((0x80, 4)),
            od::CONSUMER_HEARTBEAT => array(1, &|_| (self.consumer, 4)),
            od::PRODUCER_HEARTBEAT => only0((u32::from(self.producer_heartbeat_ms), 2)),
            od::IDENTITY => array(4, &|i| {
                let v = [
                    identity.vendor_id,
                    identity.product_code,
                    identity.revision,
                    identity.serial,
                ];
                (v[i], 4)
            }),
            od::ERROR_BEHAVIOUR => array(1, &|_| (u32::from(self.error_behaviour), 1)),
            0x1400 => comm(0x200 + id),
            0x1401 => comm((0x300 + id) | 0x8000_0000),
            0x1600 => map_obj(&self.cfg.rpdo[0]),
            0x1601 => map_obj(&self.cfg.rpdo[1]),
            0x1800 => comm(0x180 + id),
            0x1801 => comm(0x280 + id),
            0x1802 => comm((0x380 + id) | 0x8000_0000),
            0x1A00 => map_obj(&self.cfg.tpdo[0]),
            0x1A01 => map_obj(&self.cfg.tpdo[1]),
            0x1A02 => map_obj(&self.cfg.tpdo[2]),
            od::ANALOG_INPUT_16 => array(INPUTS as u8, &|i| (self.inputs[i] as u16 as u32, 2)),
            od::ANALOG_OUTPUT_16 => array(OUTPUTS as u8, &|i| (self.outputs[i] as u16 as u32, 2)),
            od::ANALOG_OUTPUT_ERROR_MODE => {
                array(OUTPUTS as u8, &|i| (u32::from(self.error_mode[i]), 1))
            }
            od::ANALOG_OUTPUT_ERROR_VALUE => {
                array(OUTPUTS as u8, &|i| (self.error_value[i] as u32, 4))
            }
            _ => Err(abort::NO_OBJECT),
        }
    }

    fn write_object(&mut self, index: u16, sub: u8, v: u32, len: u8) -> Result<(), u32> {
        let need = |n: u8| if len == n { Ok(()) } else { Err(abort::LENGTH) };
        let channel = |sub: u8| {
            if (1..=OUTPUTS as u8).contains(&sub) {
                Ok(usize::from(sub - 1))
            } else if sub == 0 {
                Err(abort::READ_ONLY)
            } else {
                Err(abort::NO_SUB)
            }
        };
        match index {
            od::PRODUCER_HEARTBEAT if sub == 0 => {
                need(2)?;
                self.producer_heartbeat_ms = v as u16;
                self.last_heartbeat_us = None;
                Ok(())
            }
            od::CONSUMER_HEARTBEAT if sub == 1 => {
                need(4)?;
                if v >> 23 != 0 {
                    return Err(abort::BAD_VALUE);
                }
                self.consumer = v;
                self.consumer_last_us = None;
                Ok(())
            }
            od::ERROR_BEHAVIOUR if sub == 1 => {
                need(1)?;
                if v > 2 {
                    return Err(abort::BAD_VALUE);
                }
                self.error_behaviour = v as u8;
                Ok(())
            }
            od::ANALOG_OUTPUT_ERROR_MODE => {
                let ch = channel(sub)?;
                need(1)?;
                if v > 1 {
                    return Err(abort::BAD_VALUE);
                }
                self.error_mode[ch] = v as u8;
                Ok(())
            }
            od::ANALOG_OUTPUT_ERROR_VALUE => {
                let ch = channel(sub)?;
                need(4)?;
                self.error_value[ch] = v as i32;
                Ok(())
            }
            od::ANALOG_OUTPUT_16 => {
                let ch = channel(sub)?;
                need(2)?;
                self.outputs[ch] = v as u16 as i16;
                self.apply_outputs();
                Ok(())
            }
            _ => match self.read_object(index, sub) {
                Ok(_) => Err(abort::READ_ONLY),
                Err(code) => Err(code),
            },
        }
    }
}
