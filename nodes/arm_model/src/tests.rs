use super::*;

#[test]
fn builds_both_arms() {
    for side in Side::BOTH {
        let arm = ArmModel::from_description(side).unwrap();
        assert_eq!(
            arm.joint_names()[0],
            format!("{}shoulder_rot", side.prefix())
        );
    }
}
