//! The one table of the suite's message types (`with_message_types!`): every type in it
//! round-trips through CDR, is named as its variant, and is what `known_types` lists.

#![allow(clippy::unwrap_used)]

use motion2vec_msgs::{RosMessage, known_types, with_message_types};

#[test]
fn every_type_of_the_table_round_trips_and_is_known() {
    macro_rules! check {
        ($($v:ident => $t:ty),* $(,)?) => {
            vec![$({
                let m = <$t>::default();
                let bytes = m.encode_cdr().unwrap();
                let back = <$t>::decode_cdr(&bytes).unwrap();
                assert_eq!(back.encode_cdr().unwrap(), bytes, "{}", <$t>::TYPE_NAME);
                assert!(
                    <$t>::TYPE_NAME.ends_with(&format!("/msg/{}", stringify!($v))),
                    "{} is not named {}",
                    <$t>::TYPE_NAME,
                    stringify!($v)
                );
                <$t>::TYPE_NAME
            }),*]
        };
    }
    let table: Vec<&str> = with_message_types!(check);
    let known: Vec<&str> = known_types().into_iter().map(|(n, _)| n).collect();
    assert_eq!(table, known);
    assert_eq!(table.len(), 13);
}
